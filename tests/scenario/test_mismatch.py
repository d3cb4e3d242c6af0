"""Persistent mismatch: each feature changes the plant as stated; closed forms on the
kinematic plant (p = 1 rejects a constant E_n, p = 2 a ramp); the robust path's compiled
run equals its numpy run with every feature on."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import pinned_atan2

import linterp as L
from linterp import native
from linterp.core.engine import simulate
from linterp.errors import LinterpError
from linterp.native import loop
from linterp.plants.mismatch import AdditiveUncertainty, polynomial_uncertainty
from linterp.scenario.sets import PIONEER_PARAMETERS, parse_scenario_set

TS = 0.1
LAM = 0.6  # every root of the closed-form runs


def _set(mismatch: dict | None, **initial) -> dict:
    data = {
        "set": {"name": "t", "Ts": TS, "duration": 4.0},
        "trajectory": [
            {"kind": "line", "speed": 0.2},
            {"kind": "circle", "radius": 1.0, "speed": 0.2},
        ],
        "initial": {"offset": 0.3, **initial},
        "plant": {"parameters": ["p3dx"], "spread": 0.05},
    }
    if mismatch is not None:
        data["mismatch"] = mismatch
    return data


def _steady_error(p: int, constant, ramp, engine) -> float:
    ref = L.make_reference("circle", TS, radius=2.0, speed=0.3, duration=200.0)
    N = 1500
    ctrl = L.LinearInterpolation.from_roots([[LAM] * (p + 1)], TS)
    plant = AdditiveUncertainty(L.Kinematic(), polynomial_uncertainty(constant, ramp, N))
    pose0 = (ref.x[0], ref.y[0], np.arctan2(ref.dy[0], ref.dx[0]))
    res = engine(ctrl, plant, ref, pose0, N)
    ex, ey = res.errors
    return float(np.hypot(ex[-1, 0], ey[-1, 0]))


ENGINES = [simulate] + ([loop.simulate] if native.available() else [])


@pytest.mark.parametrize("engine", ENGINES, ids=["numpy", "compiled"][: len(ENGINES)])
def test_integrators_reject_E_n_by_closed_form(engine):
    c = np.array([2e-3, -1e-3, 0.0])
    r = np.array([2e-6, -1e-6, 0.0])
    # p = 0: e_{n+1} = λ e_n − c, steady |e| = |c|/(1 − λ)
    assert _steady_error(0, c, 0 * r, engine) == pytest.approx(
        np.hypot(*c[:2]) / (1 - LAM), rel=1e-6
    )
    # p = 1 (a double root λ): zero steady error under a constant E_n; under a ramp r·n
    # the steady error is |r|/(1 − λ)²
    assert _steady_error(1, c, 0 * r, engine) < 1e-12
    assert _steady_error(1, 0 * c, r, engine) == pytest.approx(
        np.hypot(*r[:2]) / (1 - LAM) ** 2, rel=1e-6
    )
    # p = 2: zero steady error under the ramp too
    assert _steady_error(2, 0 * c, r, engine) < 1e-12


def test_held_gain_and_wheel_errors_scale_the_commands_for_the_whole_run():
    mm = {
        "gain_V": [-0.35, -0.15],
        "gain_W": [-0.25, 0.25],
        "wheel_radius": [-0.05, 0.05],
        "track": [-0.05, 0.05],
    }
    plain = parse_scenario_set(_set(None)).draw(1, 8)
    drawn = parse_scenario_set(_set(mm)).draw(1, 8)
    for a, b in zip(plain, drawn, strict=True):
        assert b.actuated and b.gain is not None
        # one (δ_V, δ_W) for every step, the combined gain of the three errors
        assert np.all(b.deltas == b.deltas[0]) and np.allclose(b.deltas[0], b.gain, atol=1e-15)
        assert (1 - 0.35) * 0.95 - 1 <= b.gain[0] <= (1 - 0.15) * 1.05 - 1
        assert a.pose0.tobytes() == b.pose0.tobytes()  # the rest of the draw is unchanged
    # the wheel radius scales V and W alike, the track W only: (1+ε_r), (1+ε_r)/(1+ε_b)
    only_r = parse_scenario_set(_set({"wheel_radius": 0.04})).draw(0, 1)[0]
    assert only_r.gain == pytest.approx([0.04, 0.04])
    only_b = parse_scenario_set(_set({"track": 0.25})).draw(0, 1)[0]
    assert only_b.gain == pytest.approx([0.0, 1 / 1.25 - 1])


def test_theta_bias_is_a_bias_not_a_spread():
    sset = parse_scenario_set(_set({"theta_bias": 0.2}, **{}))
    base = parse_scenario_set(_set(None))
    for a, b in zip(base.draw(0, 5), sset.draw(0, 5), strict=True):
        np.testing.assert_allclose(b.theta, a.theta * 1.2, rtol=1e-15)
    assert PIONEER_PARAMETERS["p3dx"]  # the identified set the spread and bias act on


def test_E_constant_and_ramp_magnitudes():
    sc = parse_scenario_set(_set({"E_constant": 1e-3, "E_ramp": 2e-6})).draw(4, 1)[0]
    c, r = sc.E[0], sc.E[1] - sc.E[0]
    assert np.hypot(*c[:2]) == pytest.approx(1e-3) and c[2] == 0
    assert np.hypot(*r[:2]) == pytest.approx(2e-6)
    np.testing.assert_allclose(sc.E[10] - sc.E[0], 10 * r, rtol=1e-9)


def test_noise_sigma_per_axis_and_seeded():
    sset = parse_scenario_set(_set({"noise_x": 0.02, "noise_y": 0.005, "noise_theta": 0.0}))
    a = sset.draw(7, 1)[0]
    assert a.noise.shape == (41, 3)
    assert a.noise[:, 2].tolist() == [0.0] * 41
    big = parse_scenario_set(
        {
            **_set({"noise_x": 0.02, "noise_y": 0.005}),
            "set": {"name": "t", "Ts": TS, "duration": 400.0},
        }
    )
    w = big.draw(7, 1)[0].noise
    assert w[:, 0].std() == pytest.approx(0.02, rel=0.1) and w[:, 1].std() == pytest.approx(
        0.005, rel=0.1
    )
    assert sset.draw(7, 1)[0].noise.tobytes() == a.noise.tobytes()  # same seed, same bytes
    assert sset.draw(8, 1)[0].noise.tobytes() != a.noise.tobytes()


def test_delay_integer_range_and_probability():
    delays = {sc.delay for sc in parse_scenario_set(_set({"delay": [1, 3]})).draw(0, 40)}
    assert delays == {1, 2, 3}
    none = parse_scenario_set(_set({"delay": [1, 3], "probability": 0.0})).draw(0, 5)
    assert all(sc.delay == 0 and sc.gain is None for sc in none)
    with pytest.raises(LinterpError, match="mismatch.delay"):
        parse_scenario_set(_set({"delay": [0.5, 2]}))
    with pytest.raises(LinterpError, match="mismatch.gain_V"):
        parse_scenario_set(_set({"gain_V": [-2.0, 0.0]}))


@pytest.mark.skipif(not native.available(), reason="compiled loop not built")
def test_robust_block_with_every_feature_compiled_equals_numpy():
    from linterp.scenario.config import load_config
    from linterp.scenario.windows import parse_window
    from linterp.tuning import robust

    mm = {"gain_V": [-0.35, -0.15], "gain_W": [-0.25, 0.25], "theta_bias": [-0.1, 0.1], "wheel_radius": [-0.03, 0.03],
          "track": [-0.03, 0.03], "E_constant": [0, 1e-3], "E_ramp": [0, 1e-6], "noise_x": 0.005, "noise_y": 0.005,
          "noise_theta": 0.01, "delay": [0, 2], "probability": 0.8}  # fmt: skip
    sset = parse_scenario_set(_set(mm, at_rest=0.5))
    scen = sset.draw(0, 6)
    cfg = load_config("configs/table1.toml")
    draws = np.random.default_rng(2).uniform(0.88, 0.99, (3, 3))
    ctrl = robust.build_candidates("li", 2, np.repeat(draws, 6, axis=0), cfg, "lsq", {})
    for window in (None, parse_window("late:1:3")):
        with pinned_atan2():
            got = robust.run_block(sset, scen, ctrl, 0.05, window)
            want = robust.run_block_numpy(sset, scen, ctrl, 0.05)
            if window is not None:
                want["cost_window"] = robust.run_block_numpy(
                    sset, scen, ctrl, window.cost_window(0.05)
                )["cost_reach"]
        for k in want:
            assert np.asarray(got[k]).tobytes() == np.asarray(want[k]).tobytes(), k
    assert {sc.delay for sc in scen} != {0}


def test_question_sets_ask_one_question_each():
    from linterp.scenario.sets import load_scenario_set

    ap = load_scenario_set("approach").draw(0, 16)
    assert all(
        sc.at_rest and sc.offset >= 0.2 and sc.gain is None and sc.noise is None for sc in ap
    )
    mm = load_scenario_set("mismatch")
    assert mm.window == "late:20:40"
    for sc in mm.draw(0, 16):
        assert not sc.at_rest and sc.offset <= 0.1 and sc.E is not None
        assert -0.35 * 1.02 - 0.02 <= sc.gain[0] <= -0.15 * 0.98 + 0.02 + 1e-12
    lim = load_scenario_set("limits")
    assert lim.families.unpassable == ("squares", "beyond the speed limit")
    fams = {sc.family for sc in lim.draw(0, 60)}
    assert fams == {
        "fast circles",
        "tight circles",
        "fast lemniscates",
        "squares",
        "beyond the speed limit",
    }
    nd = load_scenario_set("noise-delay").draw(0, 16)
    assert all(sc.noise is not None and 0 <= sc.delay <= 3 and sc.E is None for sc in nd)


def test_composed_set_keeps_each_members_draw():
    from linterp.scenario.sets import load_scenario_set

    rf = load_scenario_set("robust")
    assert "limits:squares" in rf.families.unpassable and rf.families.stratify
    members = {m.name: m for m, _ in rf.members}
    for sc in rf.draw(3, 24):
        name, fam = sc.family.split(":", 1)
        own = members[name].draw_one(3, sc.index)
        assert own.family == fam and own.pose0.tobytes() == sc.pose0.tobytes()
        assert own.theta.tobytes() == sc.theta.tobytes() and own.delay == sc.delay
    assert len({sc.family.split(":")[0] for sc in rf.draw(3, 24)}) == 4
