"""Sec. 5 experiments: disturbance draws, circles reference, gains sources, Parquet files,
figures, the summary (numbers recomputed from the Parquet files), CLI and baseline tuning."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from linterp import ActuatorDisturbance, Kinematic, LinterpError, simulate
from linterp.cli import app
from linterp.experiments import ControllerSpec, build_controller, resolve_specs, run_experiment
from linterp.io.results import read_frame as read_parquet
from linterp.plants.disturbance import disturbance_deltas
from linterp.report.experiments import write_summary
from linterp.scenario.config import load_config
from linterp.scenario.sec5 import circles_reference
from linterp.scenario.sec5 import experiment_scenario as setup_from_config

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "configs" / "experiments.toml"
NONE = "/nonexistent-results-dir"  # no tuning files: the config's fallback gains
# the CLI refuses a --results that does not exist; this directory holds no tuning files
NO_TUNING = str(Path(__file__).resolve().parent)

# Short versions of the three experiments (a few seconds of robot time each).
SHORT = [
    "experiments.square.side=0.5",
    "experiments.disturbance.duration=6.0",
    "experiments.disturbance.runs=4",
    "experiments.circles.radii=[0.3, 0.4, 0.5]",
    "experiments.circles.speed=0.5",
    "experiments.circles.start=[0.3, 0.0]",
]
SPECS = [
    ControllerSpec("C1", "li", {"k": 0.88, "K": []}, "test"),
    ControllerSpec("C3", "li", {"k": 0.69, "K": [0.37, 0.15]}, "test"),
    ControllerSpec("C4", "vfo", {"k_p": 1.0, "k_a": 2.0}, "test"),
    ControllerSpec("C5", "kanayama", {"K_x": 1.0, "K_y": 4.0, "K_theta": 4.0}, "test"),
]


def short_config(*extra):
    return load_config(EXPERIMENTS, [*SHORT, *extra])


# ---------------------------------------------------------------- disturbance draws


def test_disturbance_draws_reproducible_and_bounded():
    a = disturbance_deltas(7, 3, 50, 0.2)
    b = disturbance_deltas(7, 3, 50, 0.2)
    assert a.shape == (50, 2, 3)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a).max() <= 0.2
    assert not np.array_equal(a, disturbance_deltas(8, 3, 50, 0.2))
    # run m depends on (seed, m) only, not on how many runs were drawn
    np.testing.assert_array_equal(disturbance_deltas(7, 5, 50, 0.2)[:, :, :3], a)
    # the runs are different streams
    assert not np.array_equal(a[:, :, 0], a[:, :, 1])


def test_disturbance_is_the_same_for_every_controller(tmp_path):
    cfg = short_config()
    setup = setup_from_config("disturbance", cfg, "kinematic")
    # C1 alone, and C1 beside other controllers: the same disturbance, the same C1 runs
    run_experiment(setup, SPECS[:1], tmp_path / "a")
    run_experiment(setup, SPECS, tmp_path / "b")
    ma, _ = read_parquet(tmp_path / "a" / "disturbance_metrics.parquet")
    mb, _ = read_parquet(tmp_path / "b" / "disturbance_metrics.parquet")
    np.testing.assert_array_equal(ma["cost"], mb[mb["controller"] == "C1"]["cost"])
    # and every run m equals a single run with the draws of (seed, m)
    d = setup.disturbance
    deltas = disturbance_deltas(d.seed, d.runs, setup.reference.n_steps, d.bound)
    for spec in SPECS[2:]:
        for m in (0, d.runs - 1):
            plant = ActuatorDisturbance(Kinematic(), deltas[:, :, m : m + 1])
            r = simulate(
                build_controller(spec, setup.Ts),
                plant,
                setup.reference,
                setup.pose0,
                speeds0=setup.speeds0,
            )
            row = mb[(mb["controller"] == spec.label) & (mb["seed"] == m)]
            assert row["cost"].item() == r.cost


def test_disturbance_changes_the_run():
    cfg = short_config()
    s = setup_from_config("disturbance", cfg, "kinematic")
    spec = SPECS[0]
    clean = simulate(build_controller(spec, s.Ts), Kinematic(), s.reference, s.pose0)
    deltas = disturbance_deltas(0, 1, s.reference.n_steps, 0.2)
    noisy = simulate(
        build_controller(spec, s.Ts), ActuatorDisturbance(Kinematic(), deltas), s.reference, s.pose0
    )
    assert noisy.cost > clean.cost


# ---------------------------------------------------------------- references, config


def test_circles_reference_is_continuous_and_exact():
    radii = (1.5, 2.5, 3.5)
    ref, seg = circles_reference(0.1, radii, 0.3, (1.5, 0.0))
    assert list(np.unique(seg)) == list(radii)
    # every sample on its own circle, centre (1.5 − r, 0)
    np.testing.assert_allclose(np.hypot(ref.x - (1.5 - seg), ref.y), seg, atol=1e-12)
    # speed 0.3 everywhere; the path steps at most speed·Ts (no jump at the junctions)
    np.testing.assert_allclose(ref.speed, 0.3, atol=1e-12)
    steps = np.hypot(np.diff(ref.x), np.diff(ref.y))
    assert steps.max() <= 0.3 * 0.1 + 1e-12
    # total time: the three circumferences at 0.3 m/s
    assert ref.n_steps == round(2 * np.pi * sum(radii) / 0.3 / 0.1)
    with pytest.raises(LinterpError, match="radii"):
        circles_reference(0.1, (1.0, -1.0), 0.3)


def test_setup_reads_the_config():
    cfg = short_config("experiments.square.speed=0.4", "experiments.square.pose=[0.1, 0.2, 0.3]")
    s = setup_from_config("square", cfg)
    np.testing.assert_allclose(s.reference.speed, 0.4)
    assert tuple(s.pose0) == (0.1, 0.2, 0.3)
    assert (s.reference.x[0], s.reference.y[0]) == (1.0, 1.0)
    assert s.plant.name == "pioneer"
    d = setup_from_config("disturbance", cfg)
    # the documented choice: peak speed exactly the paper's V_ref = 0.3 m/s
    assert d.reference.speed.max() == pytest.approx(0.3, abs=1e-9)
    assert d.disturbance.runs == 4 and d.disturbance.bound == 0.2
    assert setup_from_config("circles", cfg, "mobilesim").plant.name == "mobilesim"


def test_specs_from_config_and_from_tuning_files(tmp_path):
    cfg = short_config()
    specs = resolve_specs(cfg, ["C1", "C2", "C4"], NONE)
    assert all(s.source.startswith("config") for s in specs)
    assert specs[0].params["k"] == pytest.approx(0.8802)  # k = r1 for p = 0
    # a tuning file: the best *ok* run wins
    df = pd.DataFrame(
        {
            "sim": [0, 1, 2],
            "r1": [0.9, 0.95, 0.91],
            "k": [0.9, 0.95, 0.91],
            "cost": [0.5, np.inf, 0.2],
            "status": ["ok", "diverged", "ok"],
        }
    )
    pq.write_table(pa.Table.from_pandas(df), tmp_path / "tune_li_lsq_p0.parquet")
    vfo = pd.DataFrame(
        {"sim": [0, 1], "k_p": [2.0, 3.0], "k_a": [3.0, 4.0], "cost": [0.1, 0.05], "status": "ok"}
    )
    pq.write_table(pa.Table.from_pandas(vfo), tmp_path / "tune_vfo_p0.parquet")
    kan = pd.DataFrame(
        {"K_x": [2.0], "K_y": [3.0], "K_theta": [4.0], "cost": [0.1], "status": ["ok"]}
    )
    pq.write_table(pa.Table.from_pandas(kan), tmp_path / "tune_kanayama.parquet")
    assert resolve_specs(cfg, ["C5"], tmp_path)[0].params == {
        "K_x": 2.0,
        "K_y": 3.0,
        "K_theta": 4.0,
    }
    specs = resolve_specs(cfg, ["C1", "C2", "C4"], tmp_path)
    assert specs[0].params == {"k": 0.91, "K": []}
    assert "tune_li_lsq_p0.parquet" in specs[0].source and "sim 2" in specs[0].source
    assert specs[1].source.startswith("config")  # no tune_li_lsq_p1.parquet there
    assert specs[2].params == {"k_p": 3.0, "k_a": 4.0}
    # use_tuning = false ignores the files
    off = resolve_specs(short_config("experiments.use_tuning=false"), ["C1"], tmp_path)
    assert off[0].source.startswith("config")


# ---------------------------------------------------------------- outputs and summary


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments")
    cfg = short_config()
    specs = resolve_specs(cfg, ["C1", "C2", "C3", "C4", "C5"], NONE)
    runs = {
        n: run_experiment(setup_from_config(n, cfg), specs, out)
        for n in ("square", "disturbance", "circles")
    }
    return out, runs, write_summary(out)


def _table(md: str, section: str) -> dict[str, list[str]]:
    """Rows of the first table after '## section': {label: cells}."""
    part = md.split(f"## {section}\n", 1)[1]
    rows = {}
    for line in part.splitlines():
        if line.startswith("## "):
            break
        m = re.match(r"\| (C\d) \|(.*)\|$", line)
        if m and m.group(1) not in rows:
            rows[m.group(1)] = [c.strip() for c in m.group(2).split("|")]
    return rows


def _recompute(df: pd.DataFrame, Ts: float) -> list[float]:
    w = df["in_window"].to_numpy()
    e2 = (df["x_ref"] - df["x"]) ** 2 + (df["y_ref"] - df["y"]) ** 2
    V, W = df["V"].to_numpy()[:-1], df["W"].to_numpy()[:-1]
    return [
        0.5 * e2[w].sum(),
        np.sqrt(e2[w]).sum() * Ts,
        e2[w].sum() * Ts,
        ((V**2 + W**2)[w[:-1]]).sum() * Ts,
        np.abs(V).max(),
        np.abs(W).max(),
    ]


@pytest.mark.parametrize("name", ["square", "circles"])
def test_summary_numbers_are_the_parquet_numbers(short_runs, name):
    out, runs, summary = short_runs
    rows = _table(summary.read_text(), name)
    assert set(rows) == {"C1", "C2", "C3", "C4", "C5"}
    for lab, cells in rows.items():
        df, meta = read_parquet(out / f"{name}_{lab}.parquet")
        assert {
            "t",
            "x",
            "y",
            "theta",
            "x_ref",
            "y_ref",
            "V",
            "W",
            "e_x",
            "e_y",
            "cum_cost",
        } <= set(df)
        vals = _recompute(df, meta["Ts"])
        res = runs[name]["results"][lab]
        if res.diverged[0]:
            assert cells[1] == "∞"
            continue
        # the engine's online metrics agree with the recorded series
        np.testing.assert_allclose(vals[:4], [res.cost, res.iae, res.ise, res.effort], rtol=1e-9)
        assert df["cum_cost"].iloc[-1] == pytest.approx(vals[0], rel=1e-12)
        # the table shows them to 4 significant digits
        np.testing.assert_allclose([float(c) for c in cells[1:7]], vals, rtol=6e-4)
    # and the headline table repeats the final costs
    head = re.search(rf"\| {name} \(final cost\) \|(.*)\|", summary.read_text()).group(1)
    first = head.split("|")[0].strip()
    df, meta = read_parquet(out / f"{name}_C1.parquet")
    assert float(first) == pytest.approx(_recompute(df, meta["Ts"])[0], rel=6e-4)


def test_disturbance_summary_is_mean_and_spread_of_the_seeds(short_runs):
    out, runs, summary = short_runs
    rows = _table(summary.read_text(), "disturbance")
    mdf, meta = read_parquet(out / "disturbance_metrics.parquet")
    assert meta["runs"] == 4 and len(mdf) == 5 * 4
    for lab, cells in rows.items():
        costs = mdf[mdf["controller"] == lab]["cost"].to_numpy()
        np.testing.assert_array_equal(costs, runs["disturbance"]["results"][lab].cost)
        mean, std = re.match(r"(\S+) ± (\S+)", cells[1]).groups()
        assert float(mean) == pytest.approx(costs.mean(), rel=6e-4)
        assert float(std) == pytest.approx(costs.std(), rel=6e-4)
    # the representative seed's time series matches its row of the metrics file
    rep = meta["representative"]
    df, tmeta = read_parquet(out / "disturbance_C1.parquet")
    assert tmeta["run"] == rep
    row = mdf[(mdf["controller"] == "C1") & (mdf["seed"] == rep)]
    assert _recompute(df, tmeta["Ts"])[0] == pytest.approx(row["cost"].item(), rel=1e-9)


def test_summary_states_the_claims(short_runs):
    text = short_runs[2].read_text()
    for name in ("square", "disturbance", "circles"):
        assert f"![{name}]({name}.png)" in text
    assert text.count("\n- C3 has the lowest cost of the paper's controllers") == 3
    assert "C4 close to C2" in text
    assert "## Controllers" in text
    assert "| C4 | C4 VFO (k_p=1, k_a=2) | config gains.C4.k_p = 1, gains.C4.k_a = 2 |" in text
    assert re.search(r"\*\*(holds|does not hold)\*\*", text)


def test_figures_are_written(short_runs):
    out = short_runs[0]
    for name in ("square", "disturbance", "circles"):
        png = out / f"{name}.png"
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_metadata_names_the_gains_and_their_source(short_runs):
    df, meta = read_parquet(short_runs[0] / "square_C4.parquet")
    assert meta["kind"] == "vfo" and meta["params"] == {"k_p": 1.0, "k_a": 2.0}
    assert meta["source"].startswith("config") and meta["plant"] == "pioneer"
    assert "k_p=1" in meta["legend"]
    df, meta = read_parquet(short_runs[0] / "circles_C1.parquet")
    assert sorted(df["segment"].unique()) == [0.3, 0.4, 0.5]


# ---------------------------------------------------------------- CLI


runner = CliRunner()


def _cli(*args):
    sets = [a for s in SHORT for a in ("--set", s)]
    return runner.invoke(app, ["experiment", "--results", NO_TUNING, *sets, *args])


def test_cli_runs_an_experiment(tmp_path):
    r = _cli("square", "--controllers", "C1,C4", "--out", str(tmp_path), "--plant", "kinematic")
    assert r.exit_code == 0, r.output
    assert "C4 VFO (k_p=1, k_a=2)" in r.output and "config" in r.output
    assert {p.name for p in tmp_path.iterdir()} == {
        "square_C1.parquet",
        "square_C4.parquet",
        "square.png",
        "summary.md",
    }
    _, meta = read_parquet(tmp_path / "square_C1.parquet")
    assert meta["plant"] == "kinematic"


@pytest.mark.parametrize(
    "args, message",
    [
        (["bogus"], "experiment NAME must be one of square, disturbance, circles or all"),
        (["square", "--controllers", "C1,C7"], "--controllers must be labels from C1"),
        (
            ["square", "--plant", "tank"],
            "--plant must be one of pioneer, mobilesim, kinematic, mujoco",
        ),
        (["square", "--runs", "0"], "--runs must be an integer >= 1"),
        (["square", "--set", "experiments.square.side=0"], "'experiments.square.side' must be"),
        (["square", "--set", "experiments.square.colour=1"], "unknown config key"),
        (["square", "--set", "gains.C4.k_a=0.5"], "k_a > k_p"),
        (["square", "--config", "missing.toml"], "does not exist"),
        (["square", "--results", str(EXPERIMENTS)], "is not a directory"),
    ],
)
def test_cli_bad_input(tmp_path, args, message):
    out = tmp_path / "out"
    r = _cli(*args, "--out", str(out))
    assert r.exit_code == 2
    assert message in r.output
    assert "Traceback" not in r.output
    assert not out.exists()  # nothing created before the input is valid


def test_tune_a_baseline(tmp_path):
    table1 = ROOT / "configs" / "table1.toml"
    args = ["tune", "--p", "0", "--n", "6", "--jobs", "1", "--config", str(table1), "--quiet"]
    sets = ["--set", "simulation.n_steps=40", "--set", "tuning.vfo.k_p=[0.5, 1.0]"]
    r = runner.invoke(app, [*args, "--controller", "vfo", "--out", str(tmp_path), *sets])
    assert r.exit_code == 0, r.output
    df = pq.read_table(tmp_path / "tune_vfo_p0.parquet").to_pandas()
    assert len(df) == 6 and df["k_p"].between(0.5, 1.0).all()
    assert (df["k_a"] > df["k_p"]).all() and (df["status"] == "ok").all()
    r = runner.invoke(app, [*args, "--controller", "kanayama", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    df = pq.read_table(tmp_path / "tune_kanayama_p0.parquet").to_pandas()
    assert {"K_x", "K_y", "K_theta", "cost"} <= set(df)
    bad = runner.invoke(
        app,
        [
            *args,
            "--controller",
            "vfo",
            "--out",
            str(tmp_path),
            "--set",
            "tuning.vfo.ka_over_kp=[0.5, 2]",
        ],
    )
    assert bad.exit_code == 2 and "ka_over_kp" in bad.output


def test_a_run_that_never_reaches_costs_infinity(tmp_path):
    # a reach distance no controller meets within the short square: window never opens
    cfg = short_config("experiments.square.reach_distance=1e-9")
    setup = setup_from_config("square", cfg, "kinematic")
    res = run_experiment(setup, SPECS[:1], tmp_path)
    assert res["results"]["C1"].window_start[0] == -1 and np.isinf(res["results"]["C1"].cost)
    rows = _table(write_summary(tmp_path).read_text(), "square")
    assert rows["C1"][0] == "never reached the trajectory" and rows["C1"][1] == "∞"


def test_separate_circles_run_each_circle_alone_from_the_origin(tmp_path):
    """`experiment circles --separate-circles`: the paper's protocol, one run per circle,
    the robot at rest at the origin, each circle from the common point; each run equals
    the same circle simulated on its own."""
    from linterp.experiments.windows import single_circle_scenarios

    args = ["experiment", "circles", "--separate-circles", "--controllers", "C1,C4",
            "--results", NO_TUNING, "--out", str(tmp_path), *[f"--set={s}" for s in SHORT]]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    cfg = short_config()
    base = setup_from_config("circles", cfg)
    specs = resolve_specs(cfg, ["C1", "C4"], NONE)
    for r, scen in single_circle_scenarios(base, cfg):
        assert set(np.unique(scen.segment)) == {r}  # one radius per run
        df, meta = read_parquet(tmp_path / f"circle-r{r:g}" / "circles_C4.parquet")
        assert (df["x"].iloc[0], df["y"].iloc[0]) == (0.0, 0.0)
        assert (df["x_ref"].iloc[0], df["y_ref"].iloc[0]) == (0.3, 0.0)
        alone = scen.run(build_controller(specs[1], scen.Ts))
        np.testing.assert_array_equal(df["x"].to_numpy(), alone.states[:, 0, 0])
        assert (tmp_path / f"circle-r{r:g}" / "summary.md").is_file()
    assert not (tmp_path / "circles_C1.parquet").exists()  # no three-circle run


def test_gains_file_gives_the_experiments_exactly_those_gains(tmp_path):
    """`experiment --gains FILE.toml`: [gains.C*] tables in the config's form, validated
    like the config; a file of anything else is refused in one line, nothing written."""
    gains = tmp_path / "gains.toml"
    sets = [f"--set={s}" for s in SHORT]

    def run_with(out):
        args = ["experiment", "square", "--controllers", "C1,C4", "--gains", str(gains)]
        return CliRunner().invoke(app, [*args, "--out", str(out), *sets])

    gains.write_text("[gains.C1]\nroots = [0.9]\n[gains.C4]\nk_p = 1.5\nk_a = 3.0\n")
    res = run_with(tmp_path / "out")
    assert res.exit_code == 0, res.output
    _, m1 = read_parquet(tmp_path / "out" / "square_C1.parquet")
    _, m4 = read_parquet(tmp_path / "out" / "square_C4.parquet")
    assert m1["params"] == {"k": 0.9, "K": []} and m4["params"] == {"k_p": 1.5, "k_a": 3.0}
    for text, fragment in (
        ("x = 1\n", "must hold only"),
        ("[gains.C1]\nroots = [1.5]\n", "roots must be"),
    ):
        gains.write_text(text)
        res = run_with(tmp_path / "bad")
        assert res.exit_code == 2 and fragment in res.stderr, res.output
        assert not (tmp_path / "bad").exists()


# ---------------------------------------------------------------- what the figures show


def test_a_diverged_run_stops_at_its_divergence(tmp_path):
    """The curves of a diverged run end at the divergence sample, marked there; they do
    not go on with the frozen robot (which made a cost climb to 6e4 m²)."""
    from linterp.report.experiments import experiment_figure

    scen = setup_from_config("circles", short_config(), "kinematic")
    bad = ControllerSpec("C2", "li", {"k": 1.3, "K": [0.0]}, "test")  # k > 1: unstable
    res = run_experiment(scen, [SPECS[0], bad], tmp_path)
    k = int(res["results"]["C2"].diverged_at[0])
    assert 0 < k < scen.reference.n_steps
    fig = experiment_figure(tmp_path, "circles", ["C1", "C2"])
    a, b, c, d, e, f = fig.axes[:6]
    colour = STYLE_OF("C2")
    for ax in (a, b, c, d):
        data = [ln for ln in ax.get_lines() if ln.get_color() == colour]
        curve, mark = data[0], data[1]  # the curve, then its × at the divergence
        assert len(curve.get_xdata()) == k + 1
        assert mark.get_marker() == "X" and len(mark.get_xdata()) == 1
    t_end = res["results"]["C2"].t[k]
    assert b.get_lines()[1].get_xdata()[-1] == pytest.approx(t_end)
    for ax in (e, f):  # the controls applied before the divergence
        assert len([ln for ln in ax.get_lines() if ln.get_color() == colour][0].get_xdata()) == k
    # the run that did not diverge goes to the end
    full = [ln for ln in b.get_lines() if ln.get_color() == STYLE_OF("C1")][0]
    assert len(full.get_xdata()) == scen.reference.n_steps + 1
    assert "diverged at t = " in fig.legends[0].get_texts()[1].get_text()


def STYLE_OF(label):
    from linterp.report.experiments import STYLES

    return STYLES[label][0]


def test_experiment_figures_style_and_titles(tmp_path):
    """Reference dashed and on top; one colour-blind-safe colour and one line style per
    controller; (b) always on a log axis; a V/W panel; the title names the variant."""
    import matplotlib.colors as mcolors

    from linterp.report.experiments import STYLES, experiment_figure

    scen = setup_from_config("square", short_config(), "kinematic")
    titles = []
    for variant in ("", "plant.saturate=false"):
        out = tmp_path / (variant or "base")
        run_experiment(scen, SPECS, out, variant)
        fig = experiment_figure(out, "square", [s.label for s in SPECS])
        a, b = fig.axes[0], fig.axes[1]
        ref = [ln for ln in a.get_lines() if ln.get_label() == "reference"][0]
        assert ref.get_linestyle() != "-" and ref.get_zorder() > max(
            ln.get_zorder() for ln in a.get_lines() if ln is not ref and ln.get_marker() != "o"
        )
        robots = [ln for ln in a.get_lines() if ln.get_label().startswith("C")]
        assert len({mcolors.to_hex(ln.get_color()) for ln in robots}) == len(SPECS)
        assert len({repr(ln._dash_pattern) for ln in robots}) == len(SPECS)  # line styles
        assert b.get_yscale() == "log"
        assert "V [m/s]" in fig.axes[4].get_ylabel() and "W [rad/s]" in fig.axes[5].get_ylabel()
        titles.append(fig._suptitle.get_text())
    assert titles[0] != titles[1] and "plant.saturate=false" in titles[1]
    # C4 and C5 no longer near-identical reds: the Okabe–Ito colours differ in hue a lot
    c4, c5 = (np.array(mcolors.to_rgb(STYLES[c][0])) for c in ("C4", "C5"))
    assert np.abs(c4 - c5).sum() > 0.5


def test_disturbance_figure_shows_every_seed(short_runs):
    """The disturbance figure shows the seeds' distribution: a median with a band, and a
    box of the final costs per controller that holds every seed's cost."""
    from linterp.report.experiments import experiment_figure

    out, runs, _ = short_runs
    band, meta = read_parquet(out / "disturbance_band.parquet")
    assert meta["runs"] == 4
    res = runs["disturbance"]["results"]["C1"]
    cum = res.cumulative_cost()
    sub = band[(band["controller"] == "C1") & (band["quantity"] == "cum_cost")]
    np.testing.assert_allclose(sub["q50"], np.median(cum, axis=1))
    np.testing.assert_allclose(sub["q_lo"], np.quantile(cum, 0.1, axis=1))
    fig = experiment_figure(out, "disturbance", ["C1", "C2", "C3", "C4", "C5"])
    b, d = fig.axes[1], fig.axes[3]
    assert len(b.collections) == 5  # one band per controller
    assert [t.get_text().split("\n")[0] for t in d.get_xticklabels()] == [
        "C1",
        "C2",
        "C3",
        "C4",
        "C5",
    ]
    # the box of C1 spans its seeds' final costs
    whisk = [ln for ln in d.get_lines()][:2]
    lo, hi = min(whisk[0].get_ydata()), max(whisk[1].get_ydata())
    assert lo == pytest.approx(res.cost.min()) and hi == pytest.approx(res.cost.max())
    assert "median of 4 seeds" in fig._suptitle.get_text()


def test_summary_tables_render(short_runs):
    """Every table of summary.md has as many cells per row as its separator."""
    from linterp.report.markdown import table_problems

    text = short_runs[2].read_text()
    assert table_problems(text) == [] and text.count("\n|---") >= 4


def test_summary_gives_the_reversing_share_of_each_run(short_runs):
    """The share of samples with V < 0, per controller: in each experiment's table and in
    the headline, equal to the share counted on the stored time series."""
    out, runs, summary = short_runs
    text = summary.read_text()
    head = text.split("Share of the samples with V < 0")[1].split("\n## ")[0]
    for name in ("square", "circles"):
        rows = _table(text, name)
        hrow = re.search(rf"\| {name} \|(.*)\|", head).group(1).split("|")
        for i, lab in enumerate(("C1", "C2", "C3", "C4", "C5")):
            df, _ = read_parquet(out / f"{name}_{lab}.parquet")
            V = df["V"].to_numpy(float)
            share = (V[np.isfinite(V)] < 0).sum() / np.isfinite(V).sum()
            assert rows[lab][-1] == f"{100 * share:.1f} %" == hrow[i].strip()
    mdf, meta = read_parquet(out / "disturbance_metrics.parquet")
    df, _ = read_parquet(out / "disturbance_C1.parquet")
    V = df["V"].to_numpy(float)
    row = mdf[(mdf["controller"] == "C1") & (mdf["seed"] == meta["representative"])]
    assert row["reversing_share"].item() == pytest.approx((V[np.isfinite(V)] < 0).mean(), abs=1e-12)


def test_reversing_share_of_a_run_built_to_reverse():
    from linterp.report.experiments import frame_metrics, reversing_share

    # backwards for 3 of 4 commands; the last sample holds no command (NaN)
    df = pd.DataFrame({"V": [-0.2, -0.1, 0.3, -0.05, np.nan], "W": [0.0] * 5,
                       "e_x": [0.1] * 5, "e_y": [0.0] * 5, "in_window": [True] * 5})  # fmt: skip
    assert reversing_share(df["V"].to_numpy()) == 0.75
    assert frame_metrics(df, 0.1)["reversing"] == 0.75
    assert np.isnan(reversing_share(np.array([np.nan])))
    assert reversing_share(np.array([0.0, 0.1])) == 0.0  # standing still is not reversing
