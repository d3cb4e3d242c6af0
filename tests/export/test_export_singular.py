"""The C step at the singular points and at random inputs, against the Python step.

The golden traces of test_export_c never meet a singular point (a tuned controller on a
smooth reference keeps away from them), so these tests put the double C step at each
guard explicitly: zero displacement, a target straight ahead or straight behind (the
``paper`` law's floor), a vanishing sinc (W → 0 and Δθ = 2π), the VFO field h* = 0 and a
reference at rest for Kanayama. The C step must take the same branch as Python and give
the same V, W and new state. A hypothesis test then compares random steps.
"""

from __future__ import annotations

import numpy as np
import pytest
from export_fixtures import needs_cc
from hypothesis import given
from hypothesis import strategies as st

from linterp.core.baselines import KanayamaState, VFOState
from linterp.core.controllers import LIState
from linterp.core.trajectories import Reference
from linterp.export.c import generate_c
from linterp.export.native import NativeController, compile_shared
from linterp.export.spec import ExportSpec

pytestmark = needs_cc

TS = 0.1
GAINS = {
    "li": {0: {"k": 0.5}, 2: {"k": 0.5, "K1": 0.3, "K2": 0.1}},
    "vfo": {0: {"k_p": 1.5, "k_a": 3.0}},
    "kanayama": {0: {"K_x": 1.0, "K_y": 8.0, "K_theta": 3.0}},
}


def make_spec(kind, p=0, v_law="lsq", options=None, theta_ref0="state", hold_delta=0.0):
    return ExportSpec(
        kind=kind, source="test", sim=0, cost=0.0, gains=GAINS[kind][p], draws={}, Ts=TS,
        config={}, version="test", v_law=v_law, theta_ref0=theta_ref0, options=options or {},
        hold_delta=hold_delta,
    )  # fmt: skip


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """(spec, Python controller, C controller) per configuration, compiled once."""
    cache = {}

    def get(kind, p=0, v_law="lsq", options=None, precision="double", theta_ref0="state",
            hold_delta=0.0):  # fmt: skip
        key = (kind, p, v_law, repr(options), precision, theta_ref0, hold_delta)
        if key not in cache:
            spec = make_spec(kind, p, v_law, options, theta_ref0, hold_delta)
            d = tmp_path_factory.mktemp("c")
            for name, content in generate_c(spec, precision, "test").items():
                path = d / name
                path.write_bytes(content) if isinstance(content, bytes) else path.write_text(
                    content
                )
            native = NativeController(compile_shared(d, spec, precision), spec, precision)
            cache[key] = (spec, spec.controller(), native)
        return cache[key]

    return get


def reference(x0, y0, x1, y1, dx=0.0, dy=0.0, ddx=0.0, ddy=0.0):
    arr = np.array
    return Reference(TS, arr([x0, x1]), arr([y0, y1]), arr([dx, dx]), arr([dy, dy]),
                     arr([ddx, ddx]), arr([ddy, ddy]))  # fmt: skip


def both_steps(python, native, state, pose, ref):
    """(V, W, new state flattened) of the Python step and of the C step."""
    pose = np.asarray(pose, dtype=float).reshape(3, 1)
    V, W, new = python.step(state, pose, ref, 0)
    Vc, Wc, new_c = native.step(native.state_from(state), pose, ref, 0)
    flat = np.concatenate([np.ravel(a) for a in new])
    flat_c = native.memory(new_c)
    return (float(V[0]), float(W[0]), flat), (float(Vc[0]), float(Wc[0]), flat_c)


def assert_same(a, b, rtol=1e-12, atol=1e-15):
    np.testing.assert_allclose([a[0], a[1]], [b[0], b[1]], rtol=rtol, atol=atol)
    np.testing.assert_allclose(a[2][: b[2].size], b[2][: a[2].size], rtol=rtol, atol=atol)


def li_state(theta_ref, p, U=None):
    U = np.zeros((p, 3, 1)) if U is None else np.asarray(U, dtype=float).reshape(p, 3, 1)
    return LIState(np.array([theta_ref]), U)


TH = 0.7
AHEAD = (np.cos(TH), np.sin(TH))
# (name, pose, reference, θ_ref): the singular geometries of the LI step
LI_CASES = [
    ("zero displacement", (1.0, 2.0, TH), reference(1.0, 2.0, 1.0, 2.0), TH),
    ("zero displacement, turning", (1.0, 2.0, TH), reference(1.0, 2.0, 1.0, 2.0), TH + 0.2),
    ("straight ahead, W = 0", (0.0, 0.0, TH), reference(0, 0, 0.05 * AHEAD[0], 0.05 * AHEAD[1]), TH),
    ("straight ahead, turning", (0.0, 0.0, TH), reference(0, 0, 0.05 * AHEAD[0], 0.05 * AHEAD[1]), TH - 0.1),
    ("straight behind", (0.0, 0.0, TH), reference(0, 0, -0.05 * AHEAD[0], -0.05 * AHEAD[1]), TH),
    ("to the side", (0.0, 0.0, 0.0), reference(0, 0, 0.0, 0.05), 0.0),
    ("sinc(Δθ/2) = 0", (0.0, 0.0, 0.0), reference(0, 0, 0.05, 0.0), -4 * np.pi),
]  # fmt: skip


@pytest.mark.parametrize("v_law", ["lsq", "arc", "paper"])
@pytest.mark.parametrize("case", LI_CASES, ids=[c[0] for c in LI_CASES])
def test_li_singular_points_match_python(build, case, v_law):
    _, pose, ref, theta_ref = case
    for p in (0, 2):
        _, python, native = build("li", p, v_law)
        U = np.linspace(-0.01, 0.02, 3 * p) if p else None
        py, c = both_steps(python, native, li_state(theta_ref, p, U), pose, ref)
        assert np.isfinite(py[0]) and np.isfinite(py[1])
        assert_same(py, c)


def test_li_singular_cases_reach_their_guards(build):
    """The cases above are singular: they produce the explicit limits, not formulas."""
    _, python, _ = build("li", 0, "paper")
    V, W, _ = python.step(li_state(TH, 0), np.array([[1.0], [2.0], [TH]]), LI_CASES[0][2], 0)
    assert V[0] == 0.0 and W[0] == 0.0  # zero displacement: nothing to do
    _, pose, ref, th_ref = LI_CASES[3]
    V, _, _ = python.step(li_state(th_ref, 0), np.reshape(pose, (3, 1)), ref, 0)
    assert abs(V[0]) > 1e5  # paper law at sin α' = 0 with Δθ ≠ 0: the 1e-9 floor
    _, lsq, _ = build("li", 0, "lsq")
    _, pose, ref, th_ref = LI_CASES[6]
    V, W, _ = lsq.step(li_state(th_ref, 0), np.reshape(pose, (3, 1)), ref, 0)
    assert V[0] == 0.0 and W[0] == pytest.approx(2 * np.pi / TS)  # min-norm V at sinc = 0
    _, pose, ref, th_ref = LI_CASES[4]
    V, _, _ = lsq.step(li_state(th_ref, 0), np.reshape(pose, (3, 1)), ref, 0)
    assert V[0] == pytest.approx(-0.05 / TS)  # behind: driven in reverse


def test_vfo_field_zero_holds_theta_a(build):
    _, python, native = build("vfo")
    ref = reference(1.0, 1.0, 1.0, 1.0)  # at rest, robot on it: h* = 0
    state = VFOState(np.array([0.3]))
    py, c = both_steps(python, native, state, (1.0, 1.0, 0.1), ref)
    assert py[2][0] == 0.3 and py[0] == 0.0  # θ_a held, no θ̇_a
    assert_same(py, c)


def test_kanayama_reference_at_rest(build):
    _, python, native = build("kanayama")
    ref = reference(1.0, 0.5, 1.0, 0.5)
    state = KanayamaState(np.array([0.4]))
    py, c = both_steps(python, native, state, (0.8, 0.4, 0.1), ref)
    assert py[2][0] == 0.4 and py[1] == 0.0  # θ_r kept, ω_r = 0 and v_r = 0
    assert_same(py, c)
    s = native.initial_state(np.array([[0.0], [0.0], [0.25]]), ref)
    assert s.value == 0.25  # at rest at t = 0: the robot's heading


def test_li_tangent_initial_state(build):
    _, python, native = build("li", 2, "lsq", theta_ref0="tangent")
    ref = reference(0, 0, 0.1, 0.1, dx=-1.0, dy=0.2)
    pose = np.array([[0.0], [0.0], [7.0]])
    py = python.initial_state(pose, ref)
    c = native.initial_state(pose, ref)
    assert c.theta_ref == pytest.approx(float(py.theta_ref[0]), rel=1e-15)


def test_li_stand_still_hold_matches_python(build):
    """A reference that stops, with the robot on it: the tuned controller holds θ_ref and
    its integrators (LinearInterpolation's ``hold``), and so does the exported step."""
    from linterp.core.controllers import HOLD

    arr = np.array
    z = np.zeros(3)
    ref = Reference(TS, arr([0.0, 0.02, 0.02]), arr([0.0, 0.0, 0.0]), z, z, z, z)
    delta = HOLD * ref.step_scale  # 1 mm: the reference's largest step is 2 cm
    _, python, native = build("li", 2, "lsq", hold_delta=delta)
    state = li_state(0.3, 2, [1e-4, -2e-4, 0.01, 3e-4, 1e-4, -0.02])
    pose = np.array([[0.0202], [0.0003], [0.1]])  # 0.36 mm from the stopped reference
    V, W, new = python.step(state, pose, ref, 1)
    assert new.theta_ref[0] == 0.3 and np.array_equal(new.U, state.U)  # held
    Vc, Wc, new_c = native.step(native.state_from(state), pose, ref, 1)
    flat = np.concatenate([np.ravel(a) for a in new])
    assert_same(
        (float(V[0]), float(W[0]), flat), (float(Vc[0]), float(Wc[0]), native.memory(new_c))
    )
    _, _, unheld = build("li", 2, "lsq")  # hold_delta = 0: eq. (9), not the hold
    Vu, Wu, _ = unheld.step(unheld.state_from(state), pose, ref, 1)
    assert (float(Vu[0]), float(Wu[0])) != (float(Vc[0]), float(Wc[0]))


finite = st.floats(-5.0, 5.0, allow_nan=False)


@given(
    kind_law=st.sampled_from(
        [("li", "lsq"), ("li", "arc"), ("li", "paper"), ("vfo", ""), ("kanayama", "")]
    ),  # fmt: skip
    pose=st.tuples(finite, finite, st.floats(-10.0, 10.0)),
    ref=st.tuples(*[finite] * 8),
    memory=st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7),
)
def test_random_steps_match_python(build, kind_law, pose, ref, memory):
    kind, law = kind_law
    p = 2 if kind == "li" else 0
    _, python, native = build(kind, p, law or "lsq")
    r = reference(*ref[:4], *ref[4:])
    if kind == "li":
        state = li_state(pose[2] + memory[0], p, memory[1:])
    elif kind == "vfo":
        state = VFOState(np.array([memory[0]]))
    else:
        state = KanayamaState(np.array([memory[0]]))
    py, c = both_steps(python, native, state, pose, r)
    # random inputs: a relative bound plus an absolute one for cancellation near zero
    assert_same(py, c, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "options",
    [
        {"antiwindup": "conditional", "limits": (0.3, 0.5)},
        {"antiwindup": "conditional", "limits": (0.3, 0.5), "gate": 0.05},
        {"antiwindup": "clamp", "clamp": 0.01},
        {"saturate_output": True, "limits": (0.3, 0.5)},
    ],
    ids=["conditional", "conditional-gate", "clamp", "saturate"],
)
def test_antiwindup_modes_match_python(build, options):
    """Each mode on a step where it acts (its output differs from the plain controller)."""
    _, plain, _ = build("li", 2, "lsq")
    _, python, native = build("li", 2, "lsq", options)
    state = li_state(0.0, 2, [0.3, -0.2, 0.1, 0.05, 0.02, -0.01])
    pose, ref = (0.0, 0.0, 0.0), reference(0.4, 0.1, 0.45, 0.12)
    py, c = both_steps(python, native, state, pose, ref)
    base = plain.step(state, np.reshape(pose, (3, 1)), ref, 0)
    assert (py[0], py[1]) != (float(base[0][0]), float(base[1][0]))
    assert_same(py, c)
