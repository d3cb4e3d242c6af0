"""One sample of every compiled controller and plant equals the numpy reference's.

The closed loop amplifies round-off differently from run to run (see
test_loop_equivalence.py), so the law itself is checked one sample at a time: from
random states, memories and references (hypothesis), the C step (linterp.native.loop.step,
the same functions the compiled closed loop calls) and the numpy step must give the same
commands, controller memory and next plant state to 1e-12 relative (plus 1e-12 absolute
in m, rad, m/s, rad/s). The literal `paper` law divides by sin α' (eq. 10), so a one-ulp
difference of the atan2 (glibc against numpy's vectorised routine) is amplified by
1/|sin α'|; it is held to 1e-9 relative.
"""

from __future__ import annotations

import helpers
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp import native
from linterp.core.baselines import VFO, Kanayama
from linterp.core.controllers import LIBackcalcState, LinearInterpolation
from linterp.core.trajectories import Reference
from linterp.native import loop
from linterp.plants import ActuatorDisturbance, MobileSim, Pioneer, UncertainKinematic

pytestmark = pytest.mark.skipif(not native.available(), reason="compiled loop not built")

TS = 0.1


def close(got, want, rtol):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    np.testing.assert_allclose(got, want, rtol=rtol, atol=1e-12)


@st.composite
def references(draw, B: int):
    """A reference sample pair per member: positions, velocities, accelerations; one in
    four pairs stands still (the LI hold)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x0, y0 = rng.normal(0, 2, B), rng.normal(0, 2, B)
    v = rng.uniform(0.0, 0.5, B) * (rng.random(B) > 0.25)
    h = rng.uniform(-np.pi, np.pi, B)
    cols = {
        "x": np.stack([x0, x0 + v * np.cos(h) * TS]),
        "y": np.stack([y0, y0 + v * np.sin(h) * TS]),
    }
    for f in ("dx", "dy", "ddx", "ddy"):
        cols[f] = rng.normal(0, 0.3, (2, B))
    return Reference(TS, name="pairs", **cols), rng


def li(B: int):
    return helpers.li_controllers(B, low=0.3, hold=st.sampled_from([None, 0.05, 0.5]))


def li_state(ctrl, rng, theta):
    """A random memory: θ_ref near the heading, integrators of either sign."""
    theta_ref = theta + rng.normal(0, 0.5, ctrl.batch)
    U = rng.normal(0, 0.3, (ctrl.p, 3, ctrl.batch))
    if ctrl.antiwindup == "backcalc":
        feas = (rng.normal(0, 0.5, ctrl.batch), rng.normal(0, 1, ctrl.batch))
        return LIBackcalcState(theta_ref, U, feas if rng.random() < 0.7 else None)
    return type(ctrl.initial_state(np.zeros((3, ctrl.batch)), _still(ctrl.batch)))(theta_ref, U)


def _still(B):
    z = np.zeros((2, B))
    return Reference(TS, x=z, y=z, dx=z, dy=z, ddx=z, ddy=z)


def pose_near(ref, rng, B):
    far = rng.random(B) < 0.3
    sd = np.where(far, 1.5, 0.05)
    return np.stack([ref.x[0] + rng.normal(0, 1, B) * sd, ref.y[0] + rng.normal(0, 1, B) * sd,
                     rng.uniform(-4 * np.pi, 4 * np.pi, B)])  # fmt: skip


def check_memory(ctrl, mem, new):
    """θ_ref,n+1 and the integrators; the last feasible command where back-calculation
    keeps one (p > 0: with p = 0 every mode is the paper's controller)."""
    want = loop.memory_from_state(ctrl, new)
    used = 1 + 3 * ctrl.p
    close(mem[:, 0], want[:, 0], 1e-12)
    close(mem[:, 1:used], want[:, 1:used], 1e-12 if ctrl.v_law != "paper" else 1e-9)
    if ctrl.antiwindup == "backcalc" and ctrl.p:
        close(mem[:, -3:], want[:, -3:], 1e-12)


@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_li_step(data):
    B = data.draw(st.integers(1, 12))
    ref, rng = data.draw(references(B))
    ctrl = data.draw(li(B))
    pose = pose_near(ref, rng, B)
    state = li_state(ctrl, rng, pose[2])
    V, W, new = ctrl.step(state, pose, ref, 0)
    cV, cW, mem, _ = loop.step(ctrl, loop.memory_from_state(ctrl, state), pose, ref, 0)
    rtol = 1e-9 if ctrl.v_law == "paper" else 1e-12
    close(cV, V, rtol)
    close(cW, W, 1e-12)
    check_memory(ctrl, mem, new)


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_baseline_steps(data):
    B = data.draw(st.integers(1, 12))
    ref, rng = data.draw(references(B))
    pose = pose_near(ref, rng, B)
    if data.draw(st.booleans()):
        kp = rng.uniform(0.1, 3.0, B)
        ctrl = VFO(kp, kp * rng.uniform(1.1, 3.0, B), TS)
    else:
        ctrl = Kanayama(
            rng.uniform(0.1, 3.0, B), rng.uniform(0.5, 30.0, B), rng.uniform(0.1, 3.0, B), TS
        )
    state = ctrl.initial_state(pose, ref)
    state = type(state)(state[0] + rng.normal(0, 0.3, B))
    V, W, new = ctrl.step(state, pose, ref, 0)
    cV, cW, mem, _ = loop.step(ctrl, loop.memory_from_state(ctrl, state), pose, ref, 0)
    close(cV, V, 1e-12)
    close(cW, W, 1e-12)
    close(mem[:, 0], new[0], 1e-12)


def plants(draw, B, rng):
    kind = draw(st.sampled_from(["kinematic", "uncertain", "mobilesim", "pioneer", "rows"]))
    if kind == "kinematic":
        plant = L.Kinematic()
    elif kind == "uncertain":
        plant = UncertainKinematic(rng.normal(0, 1e-3, (3, 2)))
    elif kind == "mobilesim":
        plant = MobileSim(substeps=draw(st.integers(1, 10)))
    else:
        rows = None
        if kind == "rows":
            rows = np.array(L.PIONEER_PARAMETERS["p3dx"])[:, None] * rng.uniform(0.8, 1.2, (6, B))
        plant = Pioneer(parameters=draw(st.sampled_from(sorted(L.PIONEER_PARAMETERS))),
                        a=draw(st.sampled_from([0.0, 0.1])), substeps=draw(st.integers(1, 10)),
                        saturate=draw(st.booleans()), saturate_accel=draw(st.booleans()),
                        theta_rows=rows)  # fmt: skip
    if draw(st.booleans()):
        plant = ActuatorDisturbance(
            plant, rng.uniform(-0.3, 0.3, (3, 2, draw(st.sampled_from([1, B]))))
        )
    return plant


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_plant_step(data):
    """The plants in C from random states and commands, saturating ones included."""
    B = data.draw(st.integers(1, 12))
    ref, rng = data.draw(references(B))
    plant = plants(data.draw, B, rng)
    pose = pose_near(ref, rng, B)
    state = plant.initial_state(pose, rng.normal(0, 0.6, (2, B)))
    ctrl = Kanayama(np.ones(B), np.ones(B), np.ones(B), TS)
    mem = loop.memory_from_state(ctrl, ctrl.initial_state(pose, ref))
    V, W, _, nxt = loop.step(ctrl, mem, state, ref, 0, plant=plant)
    n = data.draw(st.integers(0, 2))
    if n:  # the same commands at a later sample: its own disturbance and E_n
        V, W, _, nxt = loop.step(ctrl, mem, state, _shift(ref, n), n, plant=plant)
    want = plant.step(state, V, W, n, TS)
    close(nxt, want, 1e-12)


def _shift(ref, n):
    """The reference pair placed at samples n, n + 1."""
    cols = {f: np.concatenate([np.repeat(getattr(ref, f)[:1], n, axis=0), getattr(ref, f)])
            for f in ("x", "y", "dx", "dy", "ddx", "ddy")}  # fmt: skip
    return Reference(TS, name="shifted", **cols)


def test_compiled_controller_closes_the_loop_in_the_numpy_engine(table1_reference):
    """CompiledController (what the MuJoCo plant runs) in the numpy engine equals the
    compiled closed loop on the Table 1 workload."""
    rng = np.random.default_rng(3)
    ctrl = LinearInterpolation.from_roots(rng.uniform(0.88, 0.99, (8, 3)), TS)
    args = (L.Pioneer(), table1_reference, (0.0, 0.0, np.pi / 4), 600)
    kw = dict(speeds0=(np.hypot(0.2, 0.2), 0.0), record=False)
    a = L.simulate(loop.CompiledController(ctrl), *args, **kw)
    b = loop.simulate(ctrl, *args, **kw)
    np.testing.assert_array_equal(a.diverged_at, b.diverged_at)
    np.testing.assert_allclose(a.cost, b.cost, rtol=1e-12)
