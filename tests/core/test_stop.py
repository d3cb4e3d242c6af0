"""A reference that stops: the held heading of LinearInterpolation (``hold``, issue 11).

Once the reference stands still, eq. (9) points θ_ref along the residual error, whose
direction is arbitrary: the old controller turned by up to π per Ts (about 28 rad/s at
Ts = 0.1 s) to cover micrometres. Where the reference moves less than δ = η·s over a
sample (s its largest step, η = ``hold``) and the position error is below δ, the
controller now keeps θ_ref,n and its integrators, so that |W_n|·Ts is what the heading
error asks for, (1 − k)·|e_θ,n| + |ΣK_j U_j,θ|, and nothing more. Everywhere else it is
the old controller, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import TS, stopping_reference
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp.core.controllers import HOLD, V_LAWS, LinearInterpolation, LIState
from linterp.core.engine import simulate
from linterp.plants import Kinematic, Pioneer

ROOTS_P1 = [[0.880035, 0.88377]]  # p = 1, the best Table 1 (lsq) draw's roots
N_STOP = 100  # x_ref = min(0.2 t, 2) stands still from t = 10 s, n = 100
# 0.5 m off the path, facing along it, across it and against it
STARTS = [(0.0, 0.5, 0.0), (0.0, 0.5, np.pi / 2), (0.0, -0.5, np.pi)]


def closed_loop(ctrl, plant, ref, pose0, N):
    """Run ``ctrl`` on ``plant`` for N steps (batch 1), by hand, recording per step: V, W,
    what the heading error asks for in one Ts, ((1 − k)·e_θ,n + ΣK_j U_j,θ,n+1)/Ts, and
    the position error ‖(e_x,n, e_y,n)‖; plus the final pose."""
    state = plant.initial_state(np.reshape(np.asarray(pose0, float), (3, 1)))
    cs = ctrl.initial_state(state[:3], ref)
    out = np.zeros((4, N))
    for n in range(N):
        pose = state[:3]
        V, W, new = ctrl.step(cs, pose, ref, n)
        e_th = cs.theta_ref - pose[2]
        corr = np.einsum("bj,jb->b", ctrl.K, new.U[:, 2, :])
        need = ((1.0 - ctrl.k) * e_th + corr) / ctrl.Ts
        err = np.hypot(ref.x[n] - pose[0], ref.y[n] - pose[1])
        out[:, n] = V[0], W[0], need[0], err[0]
        cs = new
        state = plant.step(state, V, W, n, ctrl.Ts)
    return out, state[:3, 0]


@pytest.mark.parametrize("pose0", STARTS)
def test_a_reference_that_stops_makes_no_burst_of_w(pose0):
    """Kinematic plant, p = 1: after the stop |W| is what the heading error asks for in one
    Ts (zero here: on the kinematic plant the heading follows θ_ref exactly) and the robot
    stays within δ of the point where the reference stopped."""
    ref = stopping_reference()  # x_ref = min(0.2 t, 2), y_ref = 0
    ctrl = LinearInterpolation.from_roots(ROOTS_P1, TS)
    rec, pose = closed_loop(ctrl, Kinematic(), ref, pose0, ref.n_steps)
    V, W, need, _ = rec
    assert np.isfinite(rec).all()
    after = slice(N_STOP, None)
    # the bound: no more turn than the heading error requires in one Ts ...
    assert np.all(np.abs(W[after]) <= np.abs(need[after]) * (1 + 1e-12) + 1e-12)
    # ... which is nothing: the old controller gave 28 rad/s here (next test)
    assert np.abs(W[after]).max() < 1e-6
    assert np.abs(W[after]).max() < Pioneer().w_max  # 1.745 rad/s, the robot's limit
    delta = HOLD * ref.step_scale  # 0.05 × 0.02 m = 1 mm
    assert delta == pytest.approx(1e-3)
    assert np.hypot(pose[0] - 2.0, pose[1]) < delta
    assert np.abs(V[after]).max() < delta / TS


@pytest.mark.parametrize("pose0", STARTS)
def test_without_the_hold_the_same_stop_bursts(pose0):
    """The old controller (hold=None, eq. 9 everywhere) on the same runs: |W| of 3 to 28
    rad/s after the stop, to chase a residual error of micrometres; both agree to the bit
    while the reference moves."""
    ref = stopping_reference()
    old = LinearInterpolation.from_roots(ROOTS_P1, TS, hold=None)
    new = LinearInterpolation.from_roots(ROOTS_P1, TS)
    a = simulate(old, Kinematic(), ref, pose0)
    b = simulate(new, Kinematic(), ref, pose0)
    assert np.abs(a.W[N_STOP:]).max() > 3.0
    assert np.abs(a.W[N_STOP:]).max() > 1e6 * np.abs(b.W[N_STOP:]).max()
    assert a.W[:N_STOP].tobytes() == b.W[:N_STOP].tobytes()
    assert a.states[: N_STOP + 1].tobytes() == b.states[: N_STOP + 1].tobytes()


@pytest.mark.parametrize("v_law", V_LAWS)
@pytest.mark.parametrize("p", [0, 1, 2])
def test_the_hold_never_acts_on_the_table1_sinusoid(p, v_law):
    """The sinusoid's step never falls below 0.7 of its largest: the run is bit-identical
    with and without the hold."""
    ref = L.sinusoid(TS, 60.0)
    assert np.hypot(np.diff(ref.x), np.diff(ref.y)).min() > 0.7 * ref.step_scale
    roots = np.full((3, p + 1), 0.9) + np.linspace(0.0, 0.08, 3)[:, None]
    runs = [
        simulate(LinearInterpolation.from_roots(roots, TS, v_law=v_law, hold=h), Pioneer(),
                 ref, (0.0, 0.0, np.pi / 4))
        for h in (None, HOLD)
    ]  # fmt: skip
    for name in ("states", "V", "W"):
        assert getattr(runs[0], name).tobytes() == getattr(runs[1], name).tobytes()


def test_hold_is_validated():
    for bad in (-0.1, 1.0, float("nan"), float("inf")):
        with pytest.raises(L.LinterpError, match="hold must be"):
            LinearInterpolation.from_roots([[0.9]], TS, hold=bad)
    ref = stopping_reference()
    assert LinearInterpolation.from_roots([[0.9]], TS, hold=None).hold is None
    assert L.Reference(TS, ref.x[-3:], ref.y[-3:], *[ref.dx[-3:]] * 4).step_scale == 0.0


# ---- properties: random references that stop, random states ---------------------------


@st.composite
def stop_cases(draw):
    """A stopping reference (speed, heading, Ts, stop time), a sample n near the stop, a
    pose whose error is a random multiple of δ (10⁻⁶ δ .. 10 δ), a heading error, random
    integrators, p in 0..2 and a V law."""
    Ts = draw(st.sampled_from([0.05, 0.1, 0.2]))
    speed = draw(st.floats(0.01, 2.0))
    heading = draw(st.floats(-np.pi, np.pi))
    n_stop = draw(st.integers(1, 30))
    t_stop = (n_stop + draw(st.sampled_from([0.0, 0.001, 0.5, 0.999]))) * Ts
    ref = stopping_reference(Ts, speed, heading, t_stop, duration=40 * Ts, start=(1.0, -2.0))
    n = draw(st.integers(max(0, n_stop - 3), min(n_stop + 5, ref.n_steps - 1)))
    delta = HOLD * ref.step_scale
    r = delta * 10.0 ** draw(st.floats(-6.0, 1.0))
    phi = draw(st.floats(-np.pi, np.pi))
    th = draw(st.floats(-10.0, 10.0))
    pose = np.array([[ref.x[n] - r * np.cos(phi)], [ref.y[n] - r * np.sin(phi)], [th]])
    theta_ref = th + draw(st.floats(-1.5, 1.5))
    p = draw(st.integers(0, 2))
    roots = draw(st.lists(st.floats(0.5, 0.99), min_size=p + 1, max_size=p + 1))
    U = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3 * p, max_size=3 * p)))
    U = U.reshape(p, 3, 1) * np.array([delta, delta, 0.1])[None, :, None]
    law = draw(st.sampled_from(V_LAWS))
    return ref, n, pose, LIState(np.array([theta_ref]), U), [roots], law, delta


@settings(max_examples=300, deadline=None)
@given(stop_cases())
def test_a_step_is_the_old_one_unless_held_and_bounded_when_held(case):
    ref, n, pose, state, roots, law, delta = case
    new = LinearInterpolation.from_roots(roots, ref.Ts, v_law=law)
    old = LinearInterpolation.from_roots(roots, ref.Ts, v_law=law, hold=None)
    V, W, s = new.step(state, pose, ref, n)
    V0, W0, s0 = old.step(state, pose, ref, n)
    assert np.isfinite([V[0], W[0], s.theta_ref[0]]).all() and np.isfinite(s.U).all()
    step = np.hypot(ref.x[n + 1] - ref.x[n], ref.y[n + 1] - ref.y[n])
    err = np.hypot(ref.x[n] - pose[0, 0], ref.y[n] - pose[1, 0])
    if not (step < delta and err < delta):  # the reference moves, or the robot is off it
        assert (V.tobytes(), W.tobytes()) == (V0.tobytes(), W0.tobytes())
        assert s.theta_ref.tobytes() == s0.theta_ref.tobytes() and s.U.tobytes() == s0.U.tobytes()
        return
    # held: θ_ref and the integrators kept; |W|·Ts what the heading error asks for
    assert s.theta_ref[0] == state.theta_ref[0] and s.U.tobytes() == state.U.tobytes()
    k, K = new.k[0], new.K[0]
    e_th = state.theta_ref[0] - pose[2, 0]
    corr = K @ state.U[:, :, 0] if new.p else np.zeros(3)
    need = (1 - k) * e_th + corr[2]
    assert abs(W[0] * ref.Ts - need) <= 1e-12 * (1 + abs(need))
    # V: least squares towards a target at most step + (1 − k)·err + |corr_xy| away
    h = 0.5 * W[0] * ref.Ts
    reach = step + (1 - k) * err + np.hypot(corr[0], corr[1])
    assert abs(V[0]) * ref.Ts * abs(np.sinc(h / np.pi)) <= reach * (1 + 1e-9) + 1e-15


@st.composite
def stop_runs(draw):
    Ts = draw(st.sampled_from([0.05, 0.1]))
    speed = draw(st.floats(0.05, 0.5))
    heading = draw(st.floats(-np.pi, np.pi))
    t_stop = draw(st.floats(1.0, 4.0))
    ref = stopping_reference(Ts, speed, heading, t_stop, duration=t_stop + 3.0)
    off = draw(st.floats(0.0, 0.2))
    side = draw(st.floats(-np.pi, np.pi))
    pose0 = (off * np.cos(side), off * np.sin(side), heading + draw(st.floats(-0.5, 0.5)))
    p = draw(st.integers(0, 2))
    roots = [draw(st.lists(st.floats(0.8, 0.97), min_size=p + 1, max_size=p + 1))]
    plant = draw(st.sampled_from([Kinematic(), Pioneer()]))
    return ref, pose0, roots, draw(st.sampled_from(V_LAWS)), plant


@settings(max_examples=40, deadline=None)
@given(stop_runs())
def test_closed_loops_on_references_that_stop(case):
    """Closed loops (kinematic or Pioneer plant, p = 0..2, every V law): finite, the old
    controller's run to the bit until the first held sample, and wherever a sample is held
    |W|·Ts ≤ (1 − k)·|e_θ| + |ΣK_j U_j,θ| (on the kinematic plant, ≈ 0)."""
    ref, pose0, roots, law, plant = case
    N = ref.n_steps
    new = LinearInterpolation.from_roots(roots, ref.Ts, v_law=law)
    old = LinearInterpolation.from_roots(roots, ref.Ts, v_law=law, hold=None)
    rec, _ = closed_loop(new, plant, ref, pose0, N)
    rec0, _ = closed_loop(old, plant, ref, pose0, N)
    V, W, need, err = rec
    assert np.isfinite(rec).all()
    delta = HOLD * ref.step_scale
    still = np.hypot(np.diff(ref.x), np.diff(ref.y))[:N] < delta
    held = still & (err < delta)
    first = int(np.argmax(held)) if held.any() else N
    assert rec[:2, :first].tobytes() == rec0[:2, :first].tobytes()
    assert np.all(np.abs(W[held]) <= np.abs(need[held]) * (1 + 1e-12) + 1e-12)
    if isinstance(plant, Kinematic):
        assert np.all(np.abs(W[held]) < 1e-6)


def test_no_packaged_reference_ever_stands_still():
    """The hold acts only where a reference steps less than HOLD·s: none of the packaged
    references does (measured minima: 0.71 to 0.80 of s for the Sec. 5 experiments and the nominal
    set, 0.43 for the offset and robust sets), so their results are unchanged."""
    from helpers import ROOT

    from linterp.scenario import sec5
    from linterp.scenario.config import load_config
    from linterp.scenario.sets import load_scenario_set

    def ratio(ref):
        return np.hypot(np.diff(ref.x, axis=0), np.diff(ref.y, axis=0)).min() / ref.step_scale

    cfg = load_config(ROOT / "src/linterp/data/configs/experiments.toml")
    refs = [sec5.experiment_scenario(name, cfg).reference for name in sec5.EXPERIMENTS]
    for name in ("nominal", "offset", "robust"):
        refs += [d.reference for d in load_scenario_set(name).draw(0, 40)]
    assert min(ratio(r) for r in refs) > 0.4 > HOLD
