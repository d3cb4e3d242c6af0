"""Named windows and the metrics beside the cost, by hand from recorded runs; the
reversing share on a run built to reverse, and the constraint that refuses it."""

from __future__ import annotations

import numpy as np
import pytest

import linterp as L
from linterp import native
from linterp.core.cost import CostWindow
from linterp.core.engine import simulate
from linterp.errors import LinterpError
from linterp.native import loop
from linterp.scenario.sets import parse_scenario_set
from linterp.scenario.windows import common_start, parse_window

TS = 0.1
ENGINES = [simulate] + ([loop.simulate] if native.available() else [])
IDS = ["numpy", "compiled"][: len(ENGINES)]


@pytest.mark.parametrize("engine", ENGINES, ids=IDS)
def test_a_run_built_to_reverse_has_reversing_share_one(engine):
    # on the line, facing backwards: the LI controller follows it driving backwards, at
    # zero cost; the reversing share says so
    ref = L.make_reference("line", TS, duration=20.0, speed=0.2, heading=0.0)
    ctrl = L.LinearInterpolation.from_roots([[0.9], [0.5]], TS)
    back = engine(ctrl, L.Kinematic(), ref, (0.0, 0.0, np.pi), 150)
    assert back.values["reversing_share"].tolist() == [1.0, 1.0]
    assert np.all(back.V < 0) and np.all(back.values["cost"] < 1e-20)
    ahead = engine(ctrl, L.Kinematic(), ref, (0.0, 0.0, 0.0), 150)
    assert ahead.values["reversing_share"].tolist() == [0.0, 0.0]


@pytest.mark.parametrize("engine", ENGINES, ids=IDS)
def test_late_window_peak_and_jerk_by_hand(engine):
    ref = L.sinusoid(TS, 20.0)
    ctrl = L.LinearInterpolation.from_roots([[0.9, 0.92]], TS)
    t1, t2 = 3.0, 7.0
    res = engine(ctrl, L.Pioneer(), ref, (0.0, -0.4, 0.0), 150, window=CostWindow(t1, None, t2))
    ex, ey = res.errors
    e2 = (ex**2 + ey**2)[:, 0]
    n = np.arange(151)
    inside = (n * TS >= t1 - 1e-12) & (n * TS <= t2 + 1e-12)
    assert res.values["cost"][0] == pytest.approx(0.5 * e2[inside].sum(), rel=1e-12)
    assert res.values["peak_error"][0] == pytest.approx(np.sqrt(e2[inside]).max(), rel=1e-12)
    dV, dW = np.diff(res.V[:, 0]), np.diff(res.W[:, 0])
    assert res.values["jerk"][0] == pytest.approx(((dV**2 + dW**2) / TS).sum(), rel=1e-12)
    assert res.window_start[0] == 30


@pytest.mark.parametrize("engine", ENGINES, ids=IDS)
def test_common_window_opens_per_member(engine):
    ref = L.sinusoid(TS, 20.0)
    ctrl = L.LinearInterpolation.from_roots([[0.9], [0.9]], TS)
    res = engine(ctrl, L.Kinematic(), ref, (0.0, 0.0, np.pi / 4), 100,
                 window=CostWindow(start_n=np.array([10, 50])))  # fmt: skip
    assert res.window_start.tolist() == [10, 50]


def test_common_start_is_the_last_reach():
    r = np.array([[3, 10, -1], [7, 2, 4]])
    s = common_start(r)
    assert s[:2].tolist() == [7, 10] and s[2] > 10**6


@pytest.mark.parametrize("bad", ["late:5:2", "late:x:3", "late:1", "early", "late:-1:2"])
def test_bad_window(bad):
    with pytest.raises(LinterpError, match="^window must be"):
        parse_window(bad)


def _reversing_set() -> dict:
    return {
        "set": {"name": "rev", "Ts": TS, "duration": 10.0, "window": "late:2:10"},
        "trajectory": [{"kind": "line", "speed": 0.2}],
        "initial": {"offset": [0.01, 0.02], "heading_error": 3.14159, "at_rest": 1.0},
        "plant": {"saturate": True},
    }


def test_max_reversing_share_zero_refuses_a_reversing_candidate():
    from linterp.scenario.config import load_config
    from linterp.tuning.robust import evaluate

    sset = parse_scenario_set(_reversing_set())
    assert sset.window == "late:2:10"
    cfg = load_config("configs/table1.toml")
    res = evaluate(sset, "li", 0, np.array([[0.9], [0.95]]), cfg, n_scenarios=4, seed=0,
                   window=parse_window(sset.window))  # fmt: skip
    rev = res.matrix("reversing_share")
    assert (rev > 0.5).all()  # facing backwards, both candidates reverse most of the run
    assert res.feasible("window").all()
    assert not res.feasible("window", max_reversing_share=0.0).any()
    agg = res.aggregates("window", max_reversing_share=0.0)
    assert np.isinf(agg["cvar:0.9"]).all() and (agg["reversing_share_max"] > 0.5).all()
    # the late window's cost is a column of its own; the reach cost is still there
    assert np.isfinite(res.matrix("cost_window")).all() and "cost_reach" in res.columns
