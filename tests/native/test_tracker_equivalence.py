"""The compiled step of each field tracker (csrc/linterp_trackers.c) computes its numpy
reference's numbers (linterp.core.trackers, linterp.core.ltvlqr).

As for the LI controller and the baselines (test_loop_equivalence.py,
test_step_equivalence.py): one sample from random states, memories and references agrees
to 1e-12 relative (plus 1e-12 absolute); whole closed loops agree bit for bit with
numpy's arctan2 pinned to the C library's; and a batch equals its members run one by one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import pinned_atan2, stopping_reference
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp import native
from linterp.core.cost import METRICS, CostWindow
from linterp.core.engine import simulate
from linterp.core.ltvlqr import LTVLQR
from linterp.core.paths import RPP_DEFAULTS, RPP_SWITCHES, PurePursuit, Stanley
from linterp.core.trackers import Ramsete
from linterp.core.trajectories import Reference
from linterp.errors import LinterpError
from linterp.native import loop
from linterp.plants import ActuatorDisturbance, MobileSim, Pioneer

pytestmark = pytest.mark.skipif(not native.available(), reason="compiled loop not built")

TS = 0.1
REFERENCES = {
    "sinusoid": lambda: L.sinusoid(TS, 20.0, amplitude=1.0, omega=0.2, speed=0.2),
    "circle": lambda: L.make_reference("circle", TS, radius=1.5, speed=0.3, duration=20.0),
    "lemniscate": lambda: L.make_reference("lemniscate", TS, duration=20.0),
    "square": lambda: L.make_reference("square", TS, side=1.0, speed=0.3),
    "stop": lambda: stopping_reference(TS, speed=0.3, heading=0.7, t_stop=3.0, duration=20.0),
}


def trackers(rng, B: int):
    """One tracker family, B members with gains drawn around their defaults."""
    u = rng.random()
    if u < 0.33:
        return Ramsete(rng.uniform(0.2, 20.0, B), rng.uniform(0.05, 1.0, B), TS)
    if u < 0.55:
        g = rng.uniform([0.1, 0.05, 0.5, 0.0], [10.0, 2.0, 10.0, 0.5], (B, 4)).T
        return Stanley(*g, TS)
    if u < 0.8:
        g = {k: v * rng.uniform(0.3, 3.0, B) for k, v in RPP_DEFAULTS.items()}
        switches = {k: bool(rng.random() < 0.6) for k in RPP_SWITCHES}
        return PurePursuit(**g, **switches, Ts=TS)
    q = rng.uniform([0.01, 0.01, 0.1], [1.0, 1.0, 4.0], (B, 3)).T
    r = rng.uniform([0.1, 0.1], [4.0, 8.0], (B, 2)).T
    return LTVLQR(*q, *r, TS)


def close(got, want):
    np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-12, atol=1e-12)


def sample_reference(rng, B: int) -> Reference:
    """A reference sample pair per member; one in four stands still, some above the LQR
    table's 1 m/s."""
    v = rng.uniform(0.0, 1.5, B) * (rng.random(B) > 0.25)
    h = rng.uniform(-np.pi, np.pi, B)
    x0, y0 = rng.normal(0, 2, B), rng.normal(0, 2, B)
    cols = {
        "x": np.stack([x0, x0 + v * np.cos(h) * TS]),
        "y": np.stack([y0, y0 + v * np.sin(h) * TS]),
    }
    cols["dx"] = np.stack([v * np.cos(h)] * 2)
    cols["dy"] = np.stack([v * np.sin(h)] * 2)
    cols["ddx"], cols["ddy"] = rng.normal(0, 0.3, (2, 2, B))
    return Reference(TS, name="pairs", **cols)


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), B=st.integers(1, 12))
def test_tracker_steps(seed, B):
    rng = np.random.default_rng(seed)
    ref = sample_reference(rng, B)
    ctrl = trackers(rng, B)
    far = np.where(rng.random(B) < 0.3, 1.5, 0.05)
    pose = np.stack([ref.x[0] + rng.normal(0, 1, B) * far, ref.y[0] + rng.normal(0, 1, B) * far,
                     rng.uniform(-4 * np.pi, 4 * np.pi, B)])  # fmt: skip
    state = ctrl.initial_state(pose, ref)
    state = type(state)(state[0] + rng.normal(0, 0.3, B))
    V, W, new = ctrl.step(state, pose, ref, 0)
    cV, cW, mem, _ = loop.step(ctrl, loop.memory_from_state(ctrl, state), pose, ref, 0)
    close(cV, V)
    close(cW, W)
    close(mem[:, 0], new[0])


def _cut(ref: Reference, N: int) -> Reference:
    cols = {f: getattr(ref, f)[: N + 1] for f in ("x", "y", "dx", "dy", "ddx", "ddy")}
    return Reference(ref.Ts, name=ref.name, **cols)


def assert_same(got, want):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.tobytes() == want.tobytes()


def make_plant(kind: str, rng, N: int, B: int):
    plant = {"kinematic": L.Kinematic(), "mobilesim": MobileSim(substeps=3),
             "pioneer": Pioneer(substeps=int(rng.integers(1, 5)))}[kind]  # fmt: skip
    if rng.random() < 0.3:
        plant = ActuatorDisturbance.from_rng(plant, rng, N, 0.2, int(rng.choice([1, B])))
    return plant


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["kinematic", "mobilesim", "pioneer"]),
       refname=st.sampled_from(sorted(REFERENCES)), record=st.booleans())  # fmt: skip
def test_trackers_compiled_equal_numpy_engine(seed, kind, refname, record):
    rng = np.random.default_rng(seed)
    ref = REFERENCES[refname]()
    N, B = int(rng.integers(5, 120)), int(rng.integers(1, 7))
    ref = _cut(ref, N)  # a path follower's path is the run's samples 0..N (docs/trackers.md)
    ctrl = trackers(rng, B)
    plant = make_plant(kind, rng, N, B)
    off, heading = rng.uniform(0, 2.0), rng.uniform(-np.pi, np.pi)
    pose0 = np.array([ref.x[0] - off * np.sin(heading), ref.y[0] + off * np.cos(heading), heading])
    kw = dict(speeds0=(rng.uniform(0, 0.5), rng.uniform(-0.5, 0.5)), record=record,
              window=CostWindow(0.3, rng.choice([None, 0.05, 0.5])), divergence_distance=3.0)  # fmt: skip
    with pinned_atan2():
        want = simulate(ctrl, plant, ref, pose0, N, **kw)
        got = loop.simulate(ctrl, plant, ref, pose0, N, **kw)
    assert got is not None
    for name in ("diverged_at", "window_start") + (("states", "V", "W") if record else ()):
        assert_same(getattr(got, name), getattr(want, name))
    for m in METRICS:
        assert_same(got.metrics()[m], want.metrics()[m])


@pytest.mark.parametrize("make", [lambda: Ramsete([2.0, 0.5, 9.0], [0.7, 0.2, 0.95], TS),
                                  lambda: LTVLQR([0.0625, 0.3, 0.02], [0.125, 0.05, 0.5],
                                                 [2.0, 0.3, 1.0], [1.0, 0.2, 3.0],
                                                 [2.0, 6.0, 0.5], TS),
                                  lambda: Stanley([0.5, 3.0], [1.0, 0.1], [2.0, 6.0],
                                                  [0.0, 0.3], TS),
                                  lambda: PurePursuit.regulated(TS, lookahead_time=[1.5, 0.5])])  # fmt: skip
def test_batch_equals_single_runs(make):
    ctrl = make()
    ref = L.make_reference("lemniscate", TS, duration=30.0)
    pose0 = (ref.x[0] + 0.3, ref.y[0] - 0.2, 1.0)
    batch = loop.simulate(ctrl, Pioneer(), ref, pose0, speeds0=(0.1, 0.0), threads=2)
    for b in range(ctrl.batch):
        one = dataclasses.replace(ctrl, **{k: v[b : b + 1] for k, v in ctrl.params().items()})
        assert one.params().keys() == ctrl.params().keys()
        single = loop.simulate(one, Pioneer(), ref, pose0, speeds0=(0.1, 0.0))
        assert_same(single.states[:, :, 0], batch.states[:, :, b])
        for m in METRICS:
            assert_same(single.metrics()[m][0], batch.metrics()[m][b])


def test_path_followers_have_no_one_sample_controller():
    """Stanley reads the whole reference, so it is not wrapped as a one-sample C step
    (the MuJoCo plant then runs its numpy step)."""
    with pytest.raises(LinterpError, match="path follower"):
        loop.CompiledController(Stanley(0.5, 1.0, 2.0, 0.0, TS))
