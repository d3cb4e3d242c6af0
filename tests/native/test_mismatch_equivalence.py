"""The persistent mismatch and the named windows: numpy reference == compiled loop.

Per-member additive E_n (:class:`~linterp.plants.mismatch.AdditiveUncertainty`, on any
plant, under the actuator disturbance or not), the pose measurement noise, the control
delay, a window that closes (late window) or opens per member (common window), and the
metrics beside the cost (peak error in the window, jerk, reversing and saturated shares)
are computed by both engines; with numpy's arctan2 pinned to the C library's, every
metric, status, window start and recorded state and command must be equal to the bit
(the rule of test_loop_equivalence.py).
"""

from __future__ import annotations

import helpers
import numpy as np
import pytest
from helpers import pinned_atan2
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp import native
from linterp.core.cost import METRICS, RUN_METRICS, SHAPE_METRICS, CostWindow
from linterp.core.engine import simulate
from linterp.native import loop
from linterp.plants import ActuatorDisturbance, Pioneer
from linterp.plants.mismatch import AdditiveUncertainty

pytestmark = pytest.mark.skipif(not native.available(), reason="compiled loop not built")

TS = 0.1
ALL = METRICS + RUN_METRICS + SHAPE_METRICS


def assert_same(got, want):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape
    if got.tobytes() != want.tobytes():
        diff = np.abs(got.astype(float) - want.astype(float))
        raise AssertionError(f"{int((got != want).sum())} entries differ; worst {np.nanmax(diff)}")


def compare(ctrl, plant, ref, pose0, N, **kw):
    with pinned_atan2():
        want = simulate(ctrl, plant, ref, pose0, N, **kw)
        got = loop.simulate(ctrl, plant, ref, pose0, N, **kw)
    assert got is not None
    for name in ("diverged_at", "window_start"):
        assert_same(getattr(got, name), getattr(want, name))
    for m in ALL:
        assert_same(got.values[m], want.values[m])
    if kw.get("record", True):
        for name in ("states", "V", "W"):
            assert_same(getattr(got, name), getattr(want, name))
    return want


@st.composite
def mismatched(draw):
    N = draw(st.integers(5, 80))
    B = draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["kinematic", "pioneer"]))
    plant = L.Kinematic() if kind == "kinematic" else Pioneer(parameters="p3dx")
    E = rng.uniform(-2e-3, 2e-3, (N, 3, B)) if draw(st.booleans()) else None
    dist = draw(st.booleans())
    if E is not None and draw(st.booleans()):
        plant = AdditiveUncertainty(plant, E)
    if dist:
        plant = ActuatorDisturbance.from_rng(plant, rng, N, 0.2, B)
    if E is not None and not isinstance(plant, AdditiveUncertainty) and not dist:
        plant = AdditiveUncertainty(plant, E[:, :, 0])  # one E shared by the batch
    noise = rng.normal(0.0, 0.01, (N + 1, 3, B)) if draw(st.booleans()) else None
    delay = rng.integers(0, 4, B) if draw(st.booleans()) else None
    t1 = draw(st.sampled_from([0.0, 0.5]))
    window = CostWindow(
        start_time=t1,
        reach_distance=draw(st.sampled_from([None, 0.3])),
        end_time=draw(st.sampled_from([None, t1 + 2.0])),
        start_n=rng.integers(0, N, B) if draw(st.booleans()) else None,
    )
    ref = L.sinusoid(TS, 10.0, amplitude=1.0, omega=0.3, speed=0.2)
    off = rng.uniform(0, 1.0)
    pose0 = np.array([ref.x[0] - off, ref.y[0] + off, rng.uniform(-3, 3)])
    return dict(
        plant=plant, N=N, B=B, noise=noise, delay=delay, window=window, ref=ref, pose0=pose0
    )


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_mismatch_compiled_equals_numpy(data):
    sc = data.draw(mismatched())
    ctrl = data.draw(helpers.li_controllers(sc["B"]))
    compare(ctrl, sc["plant"], sc["ref"], sc["pose0"], sc["N"], speeds0=(0.2, 0.1),
            window=sc["window"], measurement_noise=sc["noise"], delay=sc["delay"],
            record=data.draw(st.booleans()), saturation=(0.3, 0.8))  # fmt: skip


def test_nothing_added_is_the_papers_loop(table1_reference):
    ctrl = L.LinearInterpolation.from_roots([[0.9, 0.92], [0.95, 0.96]], TS)
    a = simulate(ctrl, L.Pioneer(), table1_reference, (0.0, -0.5, 0.0), 200)
    b = simulate(ctrl, L.Pioneer(), table1_reference, (0.0, -0.5, 0.0), 200,
                 measurement_noise=np.zeros((201, 3)), delay=0)  # fmt: skip
    assert a.states.tobytes() == b.states.tobytes()


def test_delay_shifts_the_commands():
    # kinematic plant: the command applied at n is the one the controller computed at n − d
    ctrl = L.LinearInterpolation.from_roots([[0.9]], TS)
    ref = L.make_reference("line", TS, duration=5.0, speed=0.3, heading=0.0)
    d = 3
    res = simulate(ctrl, L.Kinematic(), ref, (0.0, 0.2, 0.0), 40, delay=d)
    # the plant stood still for the first d samples (zero initial speeds)
    assert np.all(res.states[: d + 1, :2, 0] == res.states[0, :2, 0])
    for n in range(d, 40):  # the step from n is the arc of eq. (4) under the command of n − d
        x, y, th = res.states[n, :, 0]
        want = L.plants.arc_step(x, y, th, res.V[n - d, 0], res.W[n - d, 0], TS)
        assert np.array(want) == pytest.approx(res.states[n + 1, :, 0], abs=1e-15)
