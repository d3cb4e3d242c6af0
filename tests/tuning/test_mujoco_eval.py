"""Validation on the MuJoCo plant: the spread mapping, batch == single scenarios, the CLI."""

import json

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
)

from typer.testing import CliRunner  # noqa: E402

from linterp.cli import app  # noqa: E402
from linterp.core.controllers import LinearInterpolation  # noqa: E402
from linterp.plants import PIONEER_PARAMETERS  # noqa: E402
from linterp.scenario.sets import SETS_DIR, load_scenario_set  # noqa: E402
from linterp.tuning.mujoco_eval import MUJOCO_SPREAD, mujoco_members, run_block_mujoco  # noqa: E402

runner = CliRunner()


def _tiny_set(tmp_path, duration="2.0"):
    text = (
        (SETS_DIR / "robust-v1.toml")
        .read_text()
        .replace("duration = 40.0", f"duration = {duration}")
    )
    f = tmp_path / "tiny.toml"
    f.write_text(text)
    return f


def test_the_spread_maps_each_draw_onto_its_mujoco_parameter(tmp_path):
    sset = load_scenario_set(_tiny_set(tmp_path))
    scen = sset.draw(0, 200)
    got = mujoco_members(sset, scen)
    for i, (k, (nom, width)) in enumerate(MUJOCO_SPREAD.items()):
        # the same uniform draw: θ_i's relative deviation over the set's spread
        unit = np.array([s.theta[i] / PIONEER_PARAMETERS[s.parameters][i] - 1 for s in scen])
        np.testing.assert_allclose(got[k], nom * (1 + width * unit / sset.spread), rtol=1e-15)
        assert np.all(np.abs(got[k] / nom - 1) <= width * (1 + 1e-12))
        assert np.ptp(got[k]) > width * nom  # it does spread: 200 draws cover the range
    nominal = load_scenario_set("nominal")  # spread 0: the nominal robot
    assert all(
        np.all(v == MUJOCO_SPREAD[k][0])
        for k, v in mujoco_members(nominal, nominal.draw(0, 3)).items()
    )


def test_candidates_times_scenarios_equal_each_scenario_alone(tmp_path):
    sset = load_scenario_set(_tiny_set(tmp_path))
    scen = sset.draw(0, 3)
    roots = np.array([[0.9, 0.92], [0.95, 0.93]])
    ctrl = LinearInterpolation.from_roots(np.repeat(roots, 3, axis=0), sset.Ts)
    block = run_block_mujoco(sset, scen, ctrl, 0.05, {"nthread": 2})
    for c in range(2):
        for s in range(3):
            one = LinearInterpolation.from_roots(roots[[c]], sset.Ts)
            alone = run_block_mujoco(sset, [scen[s]], one, 0.05)
            for k, v in alone.items():
                np.testing.assert_array_equal(block[k][3 * c + s], v[0], err_msg=k)


def test_validate_plant_mujoco_records_the_plant_and_its_version(tmp_path):
    sset = _tiny_set(tmp_path)
    gains = "tests/data/tune_li_lsq_p2_head12.parquet"
    args = ["validate", "--gains", gains, "--scenario-set", str(sset), "--n-scenarios", "3",
            "--out", str(tmp_path / "v"), "--label", "mj", "--plant", "mujoco",
            "--plant-option", "nthread=2"]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "plant mujoco" in r.output
    s = json.loads((tmp_path / "v" / "validate_mj.json").read_text())
    assert (
        s["plant"] == "mujoco" and s["versions"]["mujoco"] and s["plant_options"] == {"nthread": 2}
    )


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--plant", "gazebo"], "plant must be 'pioneer' or 'mujoco'"),
        (["--plant", "mujoco", "--plant-option", "tyre=1"], "plant option 'tyre' is not one of"),
        (["--plant", "mujoco", "--plant-option", "timestep=fast"], "must be a number"),
        (["--plant", "mujoco", "--plant-option", "timestep=0.5"], "plant.timestep"),
        (["--plant", "mujoco", "--plant-option", "friction=-1"], "plant.friction"),
        (["--plant-option", "timestep=0.005"], "apply to --plant mujoco only"),
    ],
)
def test_bad_plant_options_are_one_line_and_create_nothing(tmp_path, extra, fragment):
    out = tmp_path / "v"
    args = ["validate", "--gains", "tests/data/tune_li_lsq_p2_head12.parquet", "--scenario-set",
            "robust", "--n-scenarios", "2", "--out", str(out), *extra]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert fragment in r.output and "Traceback" not in r.output
    assert not out.exists()


def _tracker(kind: str, B: int, Ts: float):
    """B members of one of the field's trackers, gains spread around their defaults."""
    from linterp.core.ltvlqr import LTVLQR
    from linterp.core.paths import RPP_DEFAULTS, PurePursuit, Stanley
    from linterp.core.trackers import Ramsete

    f = np.linspace(0.7, 1.4, B)
    if kind == "stanley":
        return Stanley(1.0 * f, 0.5 * f, 3.0 * f, 0.1 * f, Ts)
    if kind == "rpp":
        return PurePursuit(**{k: v * f for k, v in RPP_DEFAULTS.items()}, Ts=Ts,
                           use_regulated_linear_velocity_scaling=True,
                           use_rotate_to_heading=True)  # fmt: skip
    if kind == "ramsete":
        return Ramsete(2.0 * f, 0.7 * np.ones(B), Ts)
    return LTVLQR(*(np.ones(B) * q for q in (1.0, 1.0, 0.5)), 1.0 * f, 2.0 * f, Ts)


def _member(ctrl, m: int):
    """Member m of a batch of trackers, alone: every per-member gain array sliced."""
    import dataclasses

    kw = {}
    for f in dataclasses.fields(ctrl):
        if f.init:
            v = getattr(ctrl, f.name)
            kw[f.name] = v[m : m + 1] if np.ndim(v) == 1 and len(v) == ctrl.batch else v
    return type(ctrl)(**kw)


@pytest.mark.parametrize("kind", ["stanley", "rpp", "ramsete", "ltvlqr"])
def test_every_tracker_validates_on_mujoco_and_a_block_equals_each_run_alone(tmp_path, kind):
    """The path followers have no one-sample compiled step (they read the whole reference):
    on MuJoCo they run their numpy step, the others their compiled step. Either way member
    c·S + s of a block is candidate c on scenario s alone, and no run diverges."""
    sset = load_scenario_set(_tiny_set(tmp_path))
    scen = sset.draw(0, 2)
    ctrl = _tracker(kind, 4, sset.Ts)
    block = run_block_mujoco(sset, scen, ctrl, 0.05)
    assert np.isfinite(block["cost_whole"]).all() and (block["diverged_at"] < 0).all()
    for m in range(4):
        alone = run_block_mujoco(sset, [scen[m % 2]], _member(ctrl, m), 0.05)
        for k, v in alone.items():
            np.testing.assert_array_equal(block[k][m], v[0], err_msg=f"{k}, member {m}")


def test_a_fixed_plant_parameter_replaces_the_sets_spread_for_every_scenario(tmp_path):
    """--plant-option friction=μ: every scenario on that floor; at the value a scenario drew,
    the run is that scenario's own, bit for bit."""
    sset = load_scenario_set(_tiny_set(tmp_path))
    scen = sset.draw(0, 2)
    drawn = mujoco_members(sset, scen)
    fixed = mujoco_members(sset, scen, {"friction": 0.6, "nthread": 2})
    assert (fixed["friction"] == 0.6).all() and (fixed["mass"] == drawn["mass"]).all()
    one = LinearInterpolation.from_roots(np.array([[0.9, 0.92]]), sset.Ts)
    own = run_block_mujoco(sset, [scen[1]], one, 0.05)
    same = run_block_mujoco(sset, [scen[1]], one, 0.05, {"friction": drawn["friction"][1]})
    other = run_block_mujoco(sset, [scen[1]], one, 0.05, {"friction": 0.6})
    for k in own:
        np.testing.assert_array_equal(own[k], same[k], err_msg=k)
    assert other["cost_whole"][0] != own["cost_whole"][0]
    args = ["validate", "--gains", "tests/data/tune_li_lsq_p2_head12.parquet", "--scenario-set",
            str(_tiny_set(tmp_path)), "--n-scenarios", "2", "--out", str(tmp_path / "v"),
            "--label", "mu", "--plant", "mujoco", "--plant-option", "friction=0.6"]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    from linterp.io.results import read_frame

    table, _ = read_frame(tmp_path / "v" / "validate_mu.parquet")
    assert (table["friction"] == 0.6).all() and table["mass"].nunique() == 2
