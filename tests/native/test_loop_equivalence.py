"""The compiled closed loop (linterp.native.loop) computes the numpy engine's numbers.

The numpy engine (linterp.core.engine.simulate) is the reference. The C code performs the
same floating-point operations in the same order and calls the C library's sin, cos,
hypot, sqrt and atan2. numpy computes the first four with the C library too, but on a
machine with AVX-512 its float64 arctan2 is its own vectorised routine, which differs
from glibc's by one ulp on about 7 % of inputs; a closed loop that winds up its
integrators against the Pioneer's limits, or the literal `paper` law (which divides by
sin α', eq. 10), amplifies such an ulp to 1e-3 relative over a few hundred steps.

So the two implementations are compared twice:

* :func:`pinned_atan2`: numpy's arctan2 replaced by the C library's atan2 (elementwise,
  through ``math.atan2``). Then both compute the same arithmetic, and every metric,
  status, divergence step, window start and recorded state and control must be equal to
  the bit, over random controllers, plants, references, starts and windows;
* with numpy as it is, on the Table 1 workload: costs within 1e-12 relative, statuses
  and divergence steps equal (:func:`test_table1_workload_to_1e12`).

test_step_equivalence.py checks single samples from random states to 1e-12 relative.
"""

from __future__ import annotations

import dataclasses

import helpers
import numpy as np
import pytest
from helpers import pinned_atan2, stopping_reference
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp import native
from linterp.core.baselines import VFO, Kanayama
from linterp.core.controllers import V_LAWS, LinearInterpolation
from linterp.core.cost import METRICS, CostWindow
from linterp.core.engine import simulate
from linterp.native import loop
from linterp.plants import ActuatorDisturbance, MobileSim, Pioneer, UncertainKinematic

pytestmark = pytest.mark.skipif(not native.available(), reason="compiled loop not built")

TS = 0.1


def assert_same(got, want):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.dtype == want.dtype
    if got.tobytes() != want.tobytes():
        diff = np.abs(got.astype(float) - want.astype(float))
        raise AssertionError(f"{int((got != want).sum())} entries differ; worst {np.nanmax(diff)}")


def compare(ctrl, plant, ref, pose0, N, *, speeds0=None, record=False, window=None, dd=10.0):
    kw = dict(speeds0=speeds0, record=record, window=window, divergence_distance=dd)
    with pinned_atan2():  # for the controllers' initial memory too (computed in Python)
        want = simulate(ctrl, plant, ref, pose0, N, **kw)
        got = loop.simulate(ctrl, plant, ref, pose0, N, **kw)
    assert got is not None
    for name in ("diverged_at", "window_start"):
        assert_same(getattr(got, name), getattr(want, name))
    for m in METRICS:
        assert_same(got.metrics()[m], want.metrics()[m])
    if record:
        for name in ("states", "V", "W"):
            assert_same(getattr(got, name), getattr(want, name))
    return want


REFERENCES = {
    "sinusoid": lambda: L.sinusoid(TS, 20.0, amplitude=1.0, omega=0.2, speed=0.2),
    "line": lambda: L.make_reference("line", TS, duration=20.0, speed=0.3, heading=0.4),
    "circle": lambda: L.make_reference("circle", TS, radius=1.5, speed=0.3, duration=20.0),
    "lemniscate": lambda: L.make_reference("lemniscate", TS, duration=20.0),
    "square": lambda: L.make_reference("square", TS, side=1.0, speed=0.3),
    # stands still from t = 3 s: the held heading of LinearInterpolation (``hold``)
    "stop": lambda: stopping_reference(TS, speed=0.3, heading=0.7, t_stop=3.0, duration=20.0),
}


def make_plant(kind: str, draw) -> object:
    if kind == "kinematic":
        return L.Kinematic()
    if kind == "uncertain":
        c = draw(st.lists(st.floats(-1e-3, 1e-3), min_size=3, max_size=6))
        q = len(c) // 3
        return UncertainKinematic(np.array(c[: 3 * q]).reshape(3, q) * 10.0 ** -np.arange(q))
    if kind == "mobilesim":
        return MobileSim(substeps=draw(st.integers(1, 10)))
    return Pioneer(
        parameters=draw(st.sampled_from(sorted(L.PIONEER_PARAMETERS))),
        a=draw(st.sampled_from([0.0, 0.1])),
        substeps=draw(st.integers(1, 10)),
        saturate=draw(st.booleans()),
        saturate_accel=draw(st.booleans()),
    )


@st.composite
def scenarios(draw):
    """A reference, a plant (maybe disturbed), a start (on or off the reference, at rest or
    moving), a cost window, a divergence distance and a horizon."""
    ref = REFERENCES[draw(st.sampled_from(sorted(REFERENCES)))]()
    N = draw(st.integers(5, 120))
    B = draw(st.integers(1, 9))
    plant = make_plant(
        draw(st.sampled_from(["kinematic", "uncertain", "mobilesim", "pioneer"])), draw
    )
    if draw(st.booleans()):
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        plant = ActuatorDisturbance.from_rng(plant, rng, N, 0.2, draw(st.sampled_from([1, B])))
    off = draw(st.floats(0.0, 2.0))
    heading = draw(st.floats(-np.pi, np.pi))
    pose0 = np.array([ref.x[0] - off * np.sin(heading), ref.y[0] + off * np.cos(heading), heading])
    speeds0 = (draw(st.floats(0.0, 0.5)), draw(st.floats(-0.5, 0.5)))
    window = CostWindow(
        start_time=draw(st.sampled_from([0.0, 0.3, 2.0])),
        reach_distance=draw(st.sampled_from([None, 0.05, 0.5])),
    )
    dd = draw(st.sampled_from([0.3, 1.0, 10.0]))
    return dict(ref=ref, N=N, B=B, plant=plant, pose0=pose0, speeds0=speeds0, window=window, dd=dd)


def li_controllers(B: int):
    return helpers.li_controllers(B, theta_ref0=st.sampled_from(["state", "tangent"]))


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_li_compiled_equals_numpy_engine(data):
    sc = data.draw(scenarios())
    ctrl = data.draw(li_controllers(sc["B"]))
    compare(ctrl, sc["plant"], sc["ref"], sc["pose0"], sc["N"], speeds0=sc["speeds0"],
            record=data.draw(st.booleans()), window=sc["window"], dd=sc["dd"])  # fmt: skip


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_baselines_compiled_equals_numpy_engine(data):
    sc = data.draw(scenarios())
    B = sc["B"]
    g = data.draw(st.lists(st.floats(0.1, 5.0), min_size=3 * B, max_size=3 * B))
    g = np.array(g).reshape(3, B)
    if data.draw(st.booleans()):
        ctrl = VFO(g[0], g[0] * (1.0 + g[1]), TS)
    else:
        ctrl = Kanayama(g[0], g[1] * 10.0, g[2], TS)
    compare(ctrl, sc["plant"], sc["ref"], sc["pose0"], sc["N"], speeds0=sc["speeds0"],
            record=data.draw(st.booleans()), window=sc["window"], dd=sc["dd"])  # fmt: skip


def test_paper_law_divergence_steps_match(table1_reference):
    # the literal eq. (10) diverges on the Table 1 workload (README): the divergence step of
    # every run, not only its status, must be the engine's
    rng = np.random.default_rng(7)
    ctrl = LinearInterpolation.from_roots(rng.uniform(0.88, 0.99, (40, 3)), TS, v_law="paper")
    res = compare(ctrl, L.Pioneer(), table1_reference, (0.0, 0.0, np.pi / 4), 600,
                  speeds0=(np.hypot(0.2, 0.2), 0.0))  # fmt: skip
    assert res.diverged.sum() >= 10  # the case is exercised (17 of 40 here)


def test_off_reference_start_saturates_and_matches(table1_reference):
    # at rest 1.5 m from the reference: the Pioneer's limits saturate during the approach
    rng = np.random.default_rng(8)
    for aw, kw in (("none", {}), ("conditional", {"limits": (0.75, 1.745), "gate": 0.2}),
                   ("clamp", {"clamp": 0.05})):  # fmt: skip
        ctrl = LinearInterpolation.from_roots(
            rng.uniform(0.88, 0.99, (12, 3)), TS, antiwindup=aw, **kw
        )
        res = compare(ctrl, L.Pioneer(), table1_reference, (0.0, -1.5, 0.0), 600, record=True,
                      window=CostWindow(reach_distance=0.05))  # fmt: skip
        assert (np.abs(res.states[:, 3]) >= 0.75 - 1e-12).any()  # the speed limit was reached


@pytest.mark.parametrize("plant", [L.Kinematic(), L.Pioneer(), MobileSim()], ids=lambda p: p.name)
def test_held_heading_at_a_stop_matches(plant):
    """A reference that stops with robots near it: the held rows (θ_ref and the
    integrators kept, the lsq V) are the engine's, in every anti-windup mode
    and every V law; the hold does act (hold=None gives other W)."""
    rng = np.random.default_rng(11)
    ref = stopping_reference(TS, speed=0.2, heading=-0.4, t_stop=4.0, duration=15.0)
    B = 12
    pose0 = np.stack([rng.normal(0, 0.01, B), rng.normal(0, 0.01, B), rng.normal(-0.4, 0.1, B)])
    modes = (("none", {}), ("conditional", {"limits": (0.5, 1.0)}), ("clamp", {"clamp": 0.02}))
    acted = 0
    for (aw, kw), law in zip(modes, V_LAWS, strict=True):
        for p in (0, 1, 2):
            opts = dict(v_law=law, antiwindup=aw if p else "none", **(kw if p else {}))
            roots = rng.uniform(0.85, 0.95, (B, p + 1))
            ctrl = LinearInterpolation.from_roots(roots, TS, **opts)
            res = compare(ctrl, plant, ref, pose0, ref.n_steps, speeds0=(0.2, 0.0), record=True)
            free = simulate(LinearInterpolation.from_roots(roots, TS, hold=None, **opts),
                            plant, ref, pose0, speeds0=(0.2, 0.0))  # fmt: skip
            acted += not np.array_equal(free.W, res.W)
    assert acted >= 6  # of 9: the hold acted on most runs


def _per_member(ref, B: int, rng):
    """B references, each the given one shifted by its own offset: (N + 1, B) arrays."""
    off = rng.normal(0.0, 0.5, (2, B))
    cols = {f: np.stack([getattr(ref, f)] * B, axis=1) for f in ("dx", "dy", "ddx", "ddy")}
    cols["x"] = ref.x[:, None] + off[0]
    cols["y"] = ref.y[:, None] * (1.0 + 0.3 * off[1])
    cols["dy"] = ref.dy[:, None] * (1.0 + 0.3 * off[1])
    cols["ddy"] = ref.ddy[:, None] * (1.0 + 0.3 * off[1])
    return dataclasses.replace(ref, **cols)


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_per_member_references_and_plant_rows(data):
    """Robust tuning's batches: a reference and Pioneer parameters θ1..θ6 per member,
    every controller kind, with and without the actuator disturbance."""
    sc = data.draw(scenarios())
    B, N = sc["B"], sc["N"]
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    ref = _per_member(REFERENCES["sinusoid"](), B, rng)
    base = np.array(L.PIONEER_PARAMETERS["p3dx-laser"])[:, None]
    rows = base * (1.0 + rng.uniform(-0.2, 0.2, (6, B)))
    plant = Pioneer(theta_rows=rows, saturate=data.draw(st.booleans()))
    if data.draw(st.booleans()):
        plant = ActuatorDisturbance(plant, rng.uniform(-0.2, 0.2, (N, 2, B)))
    kind = data.draw(st.sampled_from(["li", "vfo", "kanayama"]))
    if kind == "li":
        ctrl = data.draw(li_controllers(B))
    elif kind == "vfo":
        ctrl = VFO(rng.uniform(0.2, 1.0, B), rng.uniform(1.1, 3.0, B), TS)
    else:
        ctrl = Kanayama(rng.uniform(0.2, 3.0, B), rng.uniform(1.0, 20.0, B), 2.0, TS)
    pose0 = np.stack([ref.x[0] + rng.normal(0, 0.3, B), ref.y[0] + rng.normal(0, 0.3, B),
                      rng.uniform(-np.pi, np.pi, B)])  # fmt: skip
    compare(ctrl, plant, ref, pose0, N, speeds0=sc["speeds0"], record=data.draw(st.booleans()),
            window=sc["window"], dd=sc["dd"])  # fmt: skip


@pytest.mark.parametrize("v_law", ["lsq", "arc"])
def test_table1_workload_to_1e12(table1_reference, v_law):
    """Table 1's workload (the sinusoid, the Pioneer, p = 0, 1, 2, roots in (0.88, 0.99)):
    every cost within 1e-12 relative of the numpy engine's."""
    rng = np.random.default_rng(12)
    for p in (0, 1, 2):
        ctrl = LinearInterpolation.from_roots(rng.uniform(0.88, 0.99, (60, p + 1)), TS,
                                              v_law=v_law)  # fmt: skip
        args = (ctrl, L.Pioneer(), table1_reference, (0.0, 0.0, np.pi / 4), 600)
        kw = dict(speeds0=(np.hypot(0.2, 0.2), 0.0), record=False)
        want, got = simulate(*args, **kw), loop.simulate(*args, **kw)
        np.testing.assert_array_equal(got.diverged_at, want.diverged_at)
        np.testing.assert_allclose(got.cost, want.cost, rtol=1e-12, atol=0)


@pytest.mark.parametrize("aw", ["none", "conditional", "backcalc"])
def test_scenario_costs_equal_the_numpy_metrics(aw):
    """Robust tuning's columns, accumulated online in C, against the numpy path, which
    runs the tiled batch costs-only (tuning.robust.run_block_numpy)."""
    from linterp.scenario.config import load_config
    from linterp.scenario.sets import load_scenario_set
    from linterp.tuning import robust

    sset = load_scenario_set("robust-v1")
    scenarios = sset.draw(0, 6)
    opts = robust.antiwindup_for_set(sset, aw)[0]
    cfg = load_config("configs/table1.toml")
    draws = np.random.default_rng(2).uniform(0.88, 0.99, (3, 2))
    ctrl = robust.build_candidates("li", 1, np.repeat(draws, 6, axis=0), cfg, "lsq", opts)
    with pinned_atan2():
        got = robust.run_block(sset, scenarios, ctrl, 0.05)
        want = robust.run_block_numpy(sset, scenarios, ctrl, 0.05)
    assert got.keys() == want.keys()
    for k in want:
        assert_same(got[k], want[k])
