"""`simulate --scenario-set … --scenario I` rebuilds scenario I of a validation (its cost is
the validation table's row) and `validate --worst K --plot` draws the K worst."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers import small_config
from typer.testing import CliRunner

from linterp.api import replay
from linterp.cli import app
from linterp.io.results import write_tune
from linterp.report.replay import worst_scenarios
from linterp.scenario.sets import SETS_DIR, TUNING_STREAM, load_scenario_set
from linterp.tuning import tune

runner = CliRunner()
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    text = (SETS_DIR / "robust-v1.toml").read_text().replace("duration = 40.0", "duration = 6.0")
    sset = d / "tiny.toml"
    sset.write_text(text.replace('name = "robust-v1"', 'name = "tiny"'))
    gains = write_tune(tune(small_config(), 1, n=6, seed=0, jobs=1), d)
    res = runner.invoke(app, ["validate", "--gains", str(gains), "--scenario-set", str(sset),
                              "--n-scenarios", "16", "--seed", "3", "--out", str(d), "--label", "v",
                              "--worst", "4", "--plot", str(d / "worst.png")])  # fmt: skip
    assert res.exit_code == 0, res.output
    return d, gains, sset, pd.read_parquet(d / "validate_v.parquet"), res.stdout


def test_rebuilt_scenario_costs_are_the_validation_rows(validated):
    d, gains, sset, table, _ = validated
    finite = table.index[np.isfinite(table["cost_reach"])]
    never = table.index[table["reached_at"] < 0]
    assert finite.size and never.size  # both kinds of row are checked
    for i in [*finite[:3], never[0]]:
        rep, _ = replay(gains=gains, scenario_set=str(sset), scenario=int(i), seed=3)
        row = table.iloc[i]
        for col in ("cost_reach", "cost_whole", "iae", "reached_at", "diverged_at"):
            assert rep.costs[col] == row[col], col  # the path validate takes: the same bits
        # the recorded run (numpy engine) drives the same closed loop
        np.testing.assert_allclose(rep.result.cost, row["cost_reach"], rtol=1e-9)
        assert rep.scenario.kind == row["kind"] and rep.scenario.parameters == row["parameters"]


def test_simulate_command_prints_the_row_and_plots(validated, tmp_path):
    d, gains, sset, table, _ = validated
    i = int(table.index[np.isfinite(table["cost_reach"])][0])
    res = runner.invoke(app, ["simulate", "--gains", str(gains), "--scenario-set", str(sset),
                              "--scenario", str(i), "--seed", "3", "--stream", "validation",
                              "--out", str(tmp_path / "run.parquet"),
                              "--plot", str(tmp_path / "run.png")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"C^Φ from reach = {table['cost_reach'][i]:.6g}" in res.stdout
    assert f"C^Φ whole run = {table['cost_whole'][i]:.6g}" in res.stdout
    assert table["kind"][i] in res.stdout and f"plant {table['parameters'][i]}" in res.stdout
    assert (tmp_path / "run.png").read_bytes()[:8] == PNG
    run = pd.read_parquet(tmp_path / "run.parquet")
    assert run["cum_cost"].iloc[-1] == pytest.approx(table["cost_reach"][i], rel=1e-9)


def test_tuning_stream_is_the_scenario_robust_tuning_ran(validated):
    d, gains, sset, _, _ = validated
    rep, _ = replay(gains=gains, scenario_set=str(sset), scenario=2, seed=5, stream="tuning")
    ref = load_scenario_set(sset).draw(5, 3, stream=TUNING_STREAM)[2]
    np.testing.assert_array_equal(rep.scenario.pose0, ref.pose0)
    np.testing.assert_array_equal(rep.result.x_ref, ref.reference.x)


def test_validate_worst_plot_and_never_reached_status(validated):
    d, _, _, table, out = validated
    assert (d / "worst.png").read_bytes()[:8] == PNG and "wrote" in out.splitlines()[-1]
    # a row that never came within the reach distance has its own status
    never = table["reached_at"] < 0
    assert (table["status"][never & (table["diverged_at"] < 0)] == "never_reached").all()
    assert (table["status"][~never & (table["diverged_at"] < 0)] == "ok").all()


def test_worst_scenarios_order():
    t = pd.DataFrame({
        "scenario": np.arange(6),
        "cost_reach": [0.1, np.inf, 3.0, np.inf, 0.2, 3.0],
        "diverged_at": [-1, -1, -1, 40, -1, -1],
    })  # fmt: skip
    # diverged first, then never reached, then the highest finite costs, ties by index
    assert worst_scenarios(t, "reach", 4) == [3, 1, 2, 5]
    assert worst_scenarios(t, "reach", 10) == [3, 1, 2, 5, 4, 0]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--scenario", "1"], "--scenario needs --scenario-set"),
        (["--scenario-set", "robust"], "needs --scenario I"),
        (["--scenario-set", "robust", "--scenario", "1", "--p", "1"], "--p cannot be given"),
        (["--scenario-set", "robust", "--scenario", "1", "--stream", "x"], "--stream"),
    ],
)
def test_simulate_scenario_bad_input(validated, extra, fragment):
    _, gains, _, _, _ = validated
    res = runner.invoke(app, ["simulate", "--gains", str(gains), *extra])
    assert res.exit_code == 2 and fragment in res.stderr, res.output


def test_validate_worst_needs_plot(validated, tmp_path):
    _, gains, sset, _, _ = validated
    res = runner.invoke(app, ["validate", "--gains", str(gains), "--scenario-set", str(sset),
                              "--worst", "3", "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2 and "--plot" in res.stderr and not (tmp_path / "o").exists()
