"""The optional anti-windup of LinearInterpolation (our extension, not in the paper)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import linterp as L
from linterp.core.controllers import LIState, linear_velocity, wrap_angle
from linterp.core.engine import simulate as numpy_simulate
from linterp.errors import LinterpError
from linterp.experiments import build_controller, resolve_specs
from linterp.scenario.config import load_config
from linterp.scenario.sec5 import experiment_scenario

TS = 0.1
LIMITS = (0.75, 1.745)  # the Pioneer model's |u| and |ω| command limits
SINE = L.sinusoid(TS, 10.0, amplitude=1.0, omega=0.2, speed=0.2)


def paper_step(k, K, Ts, state, pose, ref, n):
    """The controller's step as it was before the extension (steps 1–6, eqs. 9–12,
    20–23, lsq law), written out plainly: the default must reproduce it bit for bit."""
    x, y, th = pose
    e = np.stack([ref.x[n] - x, ref.y[n] - y, state.theta_ref - th])
    U = state.U.copy()
    target = np.stack([ref.x[n + 1] - k * e[0], ref.y[n + 1] - k * e[1], 0.0 - k * e[2]])
    if K.shape[1]:
        U[0] += Ts * e
        for j in range(1, K.shape[1]):
            U[j] += Ts * U[j - 1]
        target += np.einsum("bj,jcb->cb", K, U)
    else:
        target += 0.0
    dx, dy = target[0] - x, target[1] - y
    d = np.hypot(dx, dy)
    alpha = np.where(d > 1e-12, wrap_angle(np.arctan2(dy, dx) - th), 0.0)
    turn = wrap_angle(2.0 * alpha)
    half = 0.5 * turn
    sigma = np.where(np.abs(alpha - half) < 1.0, 1.0, -1.0)
    dtheta = turn + target[2]
    V = linear_velocity("lsq", d, alpha, half, sigma, dtheta, Ts)
    return V, dtheta / Ts, LIState(th + turn, U)


def random_case(rng, p, B, spread, heading=np.pi):
    """Gains from roots in (0.88, 0.99), poses within ``spread`` m of the reference at
    n = 3, headings within ``heading`` rad of its tangent, random integrator states."""
    roots = rng.uniform(0.88, 0.99, size=(B, p + 1))
    k, K = L.gains_from_roots(roots, TS)
    pose = np.stack(
        [
            SINE.x[3] + rng.uniform(-spread, spread, B),
            SINE.y[3] + rng.uniform(-spread, spread, B),
            np.arctan2(SINE.dy[3], SINE.dx[3]) + rng.uniform(-heading, heading, B),
        ]
    )
    state = LIState(pose[2] + rng.normal(0, 0.2, B), rng.normal(0, 0.5, (p, 3, B)))
    return k, K, pose, state


@pytest.mark.parametrize("p", [0, 1, 2])
def test_default_is_the_paper_controller_bit_for_bit(rng, p):
    k, K, pose, state = random_case(rng, p, 64, 1.0)
    ctrl = L.LinearInterpolation(k, K, TS)
    assert ctrl.antiwindup == "none"
    got = ctrl.step(state, pose, SINE, 3)
    want = paper_step(k, K, TS, state, pose, SINE, 3)
    for a, b in zip(
        (got[0], got[1], got[2].theta_ref, got[2].U), (*want[:2], *want[2]), strict=True
    ):
        np.testing.assert_array_equal(a, b)
    # limits that are never reached and a bound never hit change nothing either
    for opts in (
        dict(antiwindup="conditional", limits=(1e12, 1e12)),
        dict(antiwindup="clamp", clamp=1e12),
    ):
        other = dataclasses.replace(ctrl, **opts).step(state, pose, SINE, 3)
        for a, b in zip((got[0], got[1], got[2].U), (other[0], other[1], other[2].U), strict=True):
            np.testing.assert_array_equal(a, b)


def test_default_whole_run_on_pioneer_unchanged():
    """A wind-up run (robot at rest 1.4 m from the square, p = 2, saturated Pioneer model):
    the default controller and the plain transcription give the same bytes."""

    @dataclasses.dataclass(frozen=True)
    class Transcribed:
        inner: L.LinearInterpolation
        name: str = "paper"

        Ts = TS
        batch = 1

        def initial_state(self, pose, reference):
            return self.inner.initial_state(pose, reference)

        def step(self, state, pose, reference, n):
            return paper_step(self.inner.k, self.inner.K, TS, state, pose, reference, n)

    ref = L.square(TS, side=2.0, speed=0.3, start=(1.0, 1.0))
    plant = L.Pioneer()
    ctrl = L.LinearInterpolation.from_roots([0.88, 0.89, 0.885], TS)
    a = numpy_simulate(ctrl, plant, ref, np.zeros(3), 120)  # the reference, like b
    b = L.simulate(Transcribed(ctrl), plant, ref, np.zeros(3), 120)
    assert np.abs(a.V).max() > 10  # it does wind up
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.V, b.V)
    np.testing.assert_array_equal(a.W, b.W)


@pytest.mark.parametrize("p", [1, 2])
def test_conditional_freezes_integrators_on_saturated_samples(rng, p):
    # robot behind the reference on its tangent, 0–1 m back, heading along it: the
    # command |V| ≈ (1 − k)·dist/Ts + 0.2 m/s falls on both sides of 0.75 m/s; small
    # heading and integrator states keep W mostly within 1.745 rad/s
    B = 200
    k, K = L.gains_from_roots(rng.uniform(0.88, 0.99, size=(B, p + 1)), TS)
    tan = np.arctan2(SINE.dy[3], SINE.dx[3])
    back = rng.uniform(0.0, 1.0, B)
    th = tan + rng.uniform(-0.05, 0.05, B)
    pose = np.stack([SINE.x[3] - back * np.cos(tan), SINE.y[3] - back * np.sin(tan), th])
    state = LIState(th + rng.normal(0, 0.01, B), rng.normal(0, 0.05, (p, 3, B)))
    plain = L.LinearInterpolation(k, K, TS)
    aw = dataclasses.replace(plain, antiwindup="conditional", limits=LIMITS)
    V0, W0, s0 = plain.step(state, pose, SINE, 3)
    V, W, s = aw.step(state, pose, SINE, 3)
    sat = (np.abs(V0) > LIMITS[0]) | (np.abs(W0) > LIMITS[1])
    assert 20 < sat.sum() < 180, sat.sum()  # both cases are exercised
    # saturated: every integrator component keeps its value, exactly
    np.testing.assert_array_equal(s.U[:, :, sat], state.U[:, :, sat])
    # and the command is the one of the frozen integrators: a controller whose update
    # is undone (U_prev chosen so that eq. (20)/(23) lands on the old U) would be
    # circular; instead compare with the plain step minus the integral increment
    # written out for p = 1: target correction K1·U_1 with U_1 unchanged
    if p == 1:
        e = np.stack([SINE.x[3] - pose[0], SINE.y[3] - pose[1], state.theta_ref - pose[2]])
        moved = LIState(state.theta_ref, state.U - TS * e)  # so that U_1 + Ts·e = U_1,old
        Vf, Wf, _ = plain.step(moved, pose, SINE, 3)
        np.testing.assert_allclose(V[sat], Vf[sat], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(W[sat], Wf[sat], rtol=1e-12, atol=1e-12)
    # unsaturated: exactly the paper's step (eq. 20, 23 applied)
    free = ~sat
    np.testing.assert_array_equal(s.U[:, :, free], s0.U[:, :, free])
    np.testing.assert_array_equal(V[free], V0[free])
    np.testing.assert_array_equal(W[free], W0[free])


def test_saturate_output_clips_to_limits(rng):
    k, K, pose, state = random_case(rng, 2, 100, 1.5)
    aw = L.LinearInterpolation(k, K, TS, antiwindup="conditional", limits=LIMITS)
    V, W, _ = dataclasses.replace(aw, saturate_output=True).step(state, pose, SINE, 3)
    V0, W0, _ = aw.step(state, pose, SINE, 3)
    np.testing.assert_array_equal(V, np.clip(V0, -LIMITS[0], LIMITS[0]))
    np.testing.assert_array_equal(W, np.clip(W0, -LIMITS[1], LIMITS[1]))


def test_clamp_bounds_the_correction(rng):
    """A vanishing clamp gives the p = 0 controller (the correction is clipped away);
    the integrators keep following eq. (20) — the clamp acts on the output only."""
    k, K, pose, state = random_case(rng, 2, 50, 0.5)
    state = LIState(state.theta_ref, 100.0 * state.U)  # wound up far beyond c
    c = 0.02
    aw = L.LinearInterpolation(k, K, TS, antiwindup="clamp", clamp=c)
    tiny = L.LinearInterpolation(k, K, TS, antiwindup="clamp", clamp=1e-300)
    p0 = L.LinearInterpolation(k, np.zeros((k.size, 0)), TS)
    _, _, s = aw.step(state, pose, SINE, 3)
    _, Wp0, _ = p0.step(LIState(state.theta_ref, np.zeros((0, 3, k.size))), pose, SINE, 3)
    _, Wtiny, _ = tiny.step(state, pose, SINE, 3)
    np.testing.assert_allclose(Wtiny, Wp0, atol=1e-9)
    # the integrators themselves are not changed by the clamp: eq. (20) still applies
    e0 = np.stack([SINE.x[3] - pose[0], SINE.y[3] - pose[1], state.theta_ref - pose[2]])
    np.testing.assert_allclose(s.U[0], state.U[0] + TS * e0, rtol=1e-13)


@pytest.mark.parametrize("mode", ["conditional", "clamp"])
def test_batch_equals_singles(rng, mode):
    k, K, pose, state = random_case(rng, 2, 16, 1.5)
    opts = dict(antiwindup=mode, limits=LIMITS, clamp=0.05, saturate_output=True)
    ctrl = L.LinearInterpolation(k, K, TS, **opts)
    V, W, s = ctrl.step(state, pose, SINE, 3)
    for b in range(k.size):
        one = L.LinearInterpolation(k[b : b + 1], K[b : b + 1], TS, **opts)
        st = LIState(state.theta_ref[b : b + 1], state.U[:, :, b : b + 1])
        v, w, s1 = one.step(st, pose[:, b : b + 1], SINE, 3)
        assert v[0] == V[b] and w[0] == W[b]
        np.testing.assert_array_equal(s1.U[:, :, 0], s.U[:, :, b])
        assert s1.theta_ref[0] == s.theta_ref[b]


def test_validation():
    with pytest.raises(LinterpError, match="antiwindup"):
        L.LinearInterpolation([0.9], [[0.1]], TS, antiwindup="backcalc")
    with pytest.raises(LinterpError, match="limits"):
        L.LinearInterpolation([0.9], [[0.1]], TS, antiwindup="conditional")
    with pytest.raises(LinterpError, match="limits"):
        L.LinearInterpolation([0.9], [[0.1]], TS, antiwindup="conditional", limits=(0.75, -1))
    with pytest.raises(LinterpError, match="clamp"):
        L.LinearInterpolation([0.9], [[0.1]], TS, antiwindup="clamp")


def test_config_passes_the_options(tmp_path):
    # tmp_path holds no tuning files: the config's fallback gains, never results/
    cfg = load_config("configs/experiments.toml", ["controller.antiwindup=conditional"])
    specs = resolve_specs(cfg, ["C1", "C3"], tmp_path)
    assert specs[1].options == {"antiwindup": "conditional", "limits": LIMITS}
    assert build_controller(specs[1], TS).antiwindup == "conditional"
    assert "anti-windup" in specs[1].describe() and "anti-windup" not in specs[0].describe()
    plain = resolve_specs(load_config("configs/experiments.toml"), ["C3"], tmp_path)
    assert plain[0].options == {}
    with pytest.raises(LinterpError, match="controller.clamp"):
        resolve_specs(
            load_config("configs/experiments.toml", ["controller.antiwindup=clamp"]),
            ["C2"],
            tmp_path,
        )
    with pytest.raises(LinterpError, match="controller.antiwindup"):
        load_config("configs/experiments.toml", ["controller.antiwindup=backcalc"])


def test_conditional_keeps_c3_commands_bounded_on_the_square():
    """Sec. 5.1 square, robot at rest at the origin, C3's gains (k = 0.692, K = 0.368,
    0.153, fallback roots of configs/experiments.toml) on the saturated Pioneer model.

    Bound from the physics: with the integrators frozen while the command is saturated,
    the command is the proportional one plus a correction that only grew on samples whose
    command was within the limits. The proportional part alone asks for at most
    V ≈ ((1 − k)·max|e| + V_ref·Ts)/Ts (|e| ≤ the 1.414 m initial distance plus an
    overshoot that cannot exceed it while the robot moves at ≤ 0.75 m/s toward a
    reference at 0.3 m/s — we allow max|e| = 2 m), i.e. 0.308·2/0.1 + 0.3 ≈ 6.5 m/s; the
    lsq law's 1/sinc(Δθ/2) ≤ π/2 factor makes it ≈ 10 m/s. Without anti-windup the same
    run commands thousands of m/s (the test asserts > 100 so it can fail both ways).
    """
    cfg = load_config("configs/experiments.toml", ["experiments.use_tuning=false"])
    setup = experiment_scenario("square", cfg)
    (spec,) = resolve_specs(cfg, ["C3"])
    bound = ((1 - spec.params["k"]) * 2.0 + 0.3 * TS) / TS * np.pi / 2
    runs = {}
    for opts in ({}, {"antiwindup": "conditional", "limits": LIMITS}):
        ctrl = build_controller(dataclasses.replace(spec, options=opts), TS)
        runs[bool(opts)] = L.simulate(
            ctrl, setup.plant, setup.reference, np.asarray(setup.pose0), window=setup.window
        )
    assert np.abs(runs[False].V).max() > 100
    assert np.abs(runs[True].V).max() < bound
    assert runs[True].cost < runs[False].cost / 5


def test_gate_freezes_far_from_the_reference(rng):
    """With gate r, a member farther than r m from the reference keeps its integrators
    even when its command is within the limits (limits set out of reach here)."""
    k, K, pose, state = random_case(rng, 2, 100, 0.5)
    far = np.hypot(SINE.x[3] - pose[0], SINE.y[3] - pose[1]) > 0.3
    assert 10 < far.sum() < 90
    aw = L.LinearInterpolation(k, K, TS, antiwindup="conditional", limits=(1e12, 1e12), gate=0.3)
    _, _, s = aw.step(state, pose, SINE, 3)
    _, _, s0 = L.LinearInterpolation(k, K, TS).step(state, pose, SINE, 3)
    np.testing.assert_array_equal(s.U[:, :, far], state.U[:, :, far])
    np.testing.assert_array_equal(s.U[:, :, ~far], s0.U[:, :, ~far])
    with pytest.raises(LinterpError, match="gate"):
        L.LinearInterpolation(k, K, TS, gate=0.3)  # gate without 'conditional'


# ------------------------------------------------------------- parsed by the controller


@pytest.mark.parametrize(
    "text, tag, want",
    [
        (None, "", {}),
        ("none", "", {}),
        ("conditional", "_conditional", {"antiwindup": "conditional", "gate": None}),
        ("Conditional:0.3", "_conditional03", {"antiwindup": "conditional", "gate": 0.3}),
        ("clamp:0.5", "_clamp05", {"antiwindup": "clamp", "clamp": 0.5}),
        ("backcalc", "_backcalc", {"antiwindup": "backcalc", "k_aw": 1.0}),
        ("backcalc:0.3", "_backcalc03", {"antiwindup": "backcalc", "k_aw": 0.3}),
    ],
)
def test_antiwindup_options_use_the_limits_given(text, tag, want):
    from linterp.core.controllers import antiwindup_options

    lim, acc = (0.4, 0.9), (0.2, 0.8)  # not the Pioneer's: they must come from the caller
    opts, got_tag = antiwindup_options(text, limits=lim, accel_limits=acc)
    assert got_tag == tag
    for k, v in want.items():
        assert opts[k] == v
    if want.get("antiwindup") in ("conditional", "backcalc"):
        assert opts["limits"] == lim
    assert ("accel_limits" in opts) == (want.get("antiwindup") == "backcalc")
    if "accel_limits" in opts:
        assert opts["accel_limits"] == acc
        ctrl = L.LinearInterpolation.from_roots(np.array([[0.9, 0.9]]), TS, **opts)
        assert ctrl.limits == lim and ctrl.accel_limits == acc


@pytest.mark.parametrize(
    "text, match",
    [
        ("magic", r"^antiwindup must be one of none, conditional, clamp, backcalc \(with :value\); got 'magic'$"),
        ("clamp", r"^antiwindup clamp needs a bound in m/rad, e\.g\. clamp:0\.5$"),
        ("clamp:x", r"^antiwindup value must be a number; got 'clamp:x'$"),
        ("backcalc:2", r"^antiwindup 'backcalc:2': k_aw must be in \(0, 1\]"),
        ("conditional:-1", r"^antiwindup 'conditional:-1': gate must be"),
    ],
)  # fmt: skip
def test_antiwindup_options_errors_are_one_line(text, match):
    from linterp.core.controllers import antiwindup_options

    with pytest.raises(LinterpError, match=match) as exc:
        antiwindup_options(text, limits=LIMITS, accel_limits=(0.3, 1.745))
    assert exc.value.param == "antiwindup"
    assert "\n" not in str(exc.value)


def test_robust_antiwindup_takes_the_limits_of_the_sets_pioneer():
    from linterp.scenario.sets import load_scenario_set
    from linterp.tuning.robust import antiwindup_for_set, set_plant

    sset = load_scenario_set("robust-v1")
    plant = set_plant(sset)
    opts, tag = antiwindup_for_set(sset, "backcalc:0.3")
    assert tag == "_backcalc03"
    assert opts["limits"] == (plant.u_max, plant.w_max)
    assert opts["accel_limits"] == (plant.du_max, plant.dw_max)
    assert plant.saturate == sset.saturate and plant.saturate_accel == sset.saturate
