"""The candidates × scenarios cost matrix equals per-scenario single runs, for any chunking."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from linterp import simulate  # the compiled loop, as the cost matrix
from linterp.core.cost import CostWindow
from linterp.errors import LinterpError
from linterp.plants import ActuatorDisturbance, Pioneer
from linterp.scenario import Scenario
from linterp.scenario.config import load_config
from linterp.scenario.sets import load_scenario_set, parse_scenario_set
from linterp.tuning import draw, resolve_run, run_chunk
from linterp.tuning.robust import build_candidates, check_scenario_memory, evaluate

CFG = load_config(ROOT / "configs/table1.toml", [])


def _draw(cfg, p, n, seed, controller="li"):
    return draw(resolve_run(cfg, p, n=n, seed=seed, controller=controller))


def _short(name: str, duration: float = 8.0):
    s = load_scenario_set(name)
    import dataclasses

    return dataclasses.replace(s, n_steps=int(round(duration / s.Ts)))


def _single(sset, sc, controller, p, row, reach):
    ctrl = build_candidates(controller, p, row[None, :], CFG, "lsq", {})
    plant = Pioneer(
        parameters=sc.parameters, saturate=sset.saturate, saturate_accel=sset.saturate,
        theta_rows=sc.theta[:, None],
    )  # fmt: skip
    if sc.disturbance_bound > 0:
        plant = ActuatorDisturbance(plant, sc.deltas[:, :, None])
    window = CostWindow(reach_distance=reach) if reach else CostWindow()
    return simulate(ctrl, plant, sc.reference, sc.pose0, sset.n_steps, speeds0=sc.speeds0,
                    window=window, record=False, divergence_distance=sset.divergence_distance)  # fmt: skip


@pytest.mark.parametrize(("controller", "p"), [("li", 1), ("vfo", 0), ("kanayama", 0)])
def test_cost_matrix_equals_single_runs(controller, p):
    sset = _short("robust-v1")
    draws = _draw(CFG, p, 2, 3, controller)
    res = evaluate(sset, controller, p, draws, CFG, n_scenarios=3, seed=0, reach_distance=0.3)
    scen = sset.draw(0, 3)
    assert {sc.disturbance_bound > 0 for sc in scen} == {True, False}
    for c in range(2):
        for s in range(3):
            reach = _single(sset, scen[s], controller, p, draws[c], 0.3)
            whole = _single(sset, scen[s], controller, p, draws[c], None)
            assert res.matrix("cost_reach")[c, s] == reach.metrics()["cost"][0]
            assert res.matrix("cost_whole")[c, s] == whole.metrics()["cost"][0]
            assert res.matrix("iae")[c, s] == whole.metrics()["iae"][0]
            assert res.matrix("effort")[c, s] == whole.metrics()["effort"][0]
            assert res.matrix("reached_at")[c, s] == reach.window_start[0]
            assert res.matrix("diverged_at")[c, s] == whole.diverged_at[0]


def test_nominal_set_reproduces_table1_tuning_costs():
    """The nominal set with the reach window off is the Table 1 tuning, number for number."""
    sset = _short("nominal", 10.0)
    cfg = load_config(ROOT / "configs/table1.toml", ["simulation.n_steps=100"])
    draws = _draw(cfg, 2, 4, 0)
    res = evaluate(sset, "li", 2, draws, cfg, n_scenarios=2, seed=0)
    ref = run_chunk(resolve_run(cfg, 2, v_law="lsq"), draws)
    np.testing.assert_array_equal(res.matrix("cost_whole")[:, 0], ref["cost"])
    np.testing.assert_array_equal(res.matrix("cost_whole")[:, 1], ref["cost"])
    assert Scenario.from_config(cfg).n_steps == sset.n_steps


def test_chunking_jobs_and_backend_do_not_change_the_matrix():
    sset = _short("robust-v1", 5.0)
    draws = _draw(CFG, 2, 5, 1)
    a = evaluate(sset, "li", 2, draws, CFG, n_scenarios=4, seed=2)
    b = evaluate(sset, "li", 2, draws, CFG, n_scenarios=4, seed=2, chunk_size=2, jobs=2,
                 backend="threads")  # fmt: skip
    for k, v in a.columns.items():
        np.testing.assert_array_equal(v, b.columns[k], err_msg=k)
    agg = a.aggregates("whole")
    assert list(agg["sim"]) == list(range(5))


def test_divergence_makes_a_candidate_infeasible():
    sset = _short("robust-v1", 5.0)
    res = evaluate(sset, "li", 0, np.array([[0.9], [0.95]]), CFG, n_scenarios=3, seed=0)
    res.columns["diverged_at"][1] = 7  # candidate 0, scenario 1 diverged
    res.columns["cost_whole"][1] = np.inf
    agg = res.aggregates("whole")
    assert not agg["feasible"][0] and agg["feasible"][1]
    assert np.isinf(agg["mean"][0]) and np.isfinite(agg["mean"][1])
    bounded = res.aggregates("whole", max_saturated_share=-1.0)
    assert not bounded["feasible"].any()


def test_parse_rejects_nothing_of_the_packaged_sets():
    import sys

    from linterp.scenario.sets import SETS_DIR

    tomllib = __import__("tomllib") if sys.version_info >= (3, 11) else __import__("tomli")
    for f in SETS_DIR.glob("*.toml"):
        parse_scenario_set(tomllib.loads(f.read_text()))


def test_an_evaluation_too_large_for_memory_is_refused_with_its_size():
    """n_scenarios scenarios hold their references (about 70 bytes a sample): refused up
    front, naming the size, when they and the n × n_scenarios table cannot fit."""
    sset = load_scenario_set("nominal")  # 600 steps: about 44 KB a scenario
    need = check_scenario_memory(sset, 2, 1000, available=10**12)
    assert 1000 * 40e3 < need < 1000 * 60e3 + 2 * 1000 * 1000
    with pytest.raises(LinterpError, match=r"n_scenarios = 1000 needs about 0.0\d+ GB") as exc:
        check_scenario_memory(sset, 2, 1000, available=10**6)
    assert exc.value.param == "n_scenarios"
    with pytest.raises(LinterpError, match="n_scenarios must be an integer >= 1"):
        check_scenario_memory(sset, 2, 0)


@pytest.mark.parametrize("backend", ["sequential", "threads"])
def test_progress_counts_the_candidates_as_chunks_finish_and_changes_nothing(backend):
    sset = _short("robust-v1", 5.0)
    draws = _draw(CFG, 1, 7, 3)
    counts = []
    kw = dict(n_scenarios=2, seed=1, chunk_size=2, jobs=2, backend=backend)
    a = evaluate(sset, "li", 1, draws, CFG, **kw)
    b = evaluate(sset, "li", 1, draws, CFG, progress=counts.append, **kw)
    assert counts == [2, 4, 6, 7]  # chunks of 2 candidates, in order, the last one short
    for k, v in a.columns.items():
        np.testing.assert_array_equal(v, b.columns[k], err_msg=k)
