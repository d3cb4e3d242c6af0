"""Stanley, pure pursuit and Regulated Pure Pursuit against closed forms (docs/trackers.md).

Pure pursuit: κ = 2·y_L/L_d² for a straight path beside the robot, κ = 1/R on a circle,
RPP's regulation v·R/r_min floored at its minimum speed, its velocity-scaled lookahead
and its rotation on the spot, and the straight-line linearisation as for Stanley below.


* the projection onto the path's polyline: the nearest point, found from the last
  segment on, and a follower stops at the end of a path that stops;
* straight-line convergence: with a = k_e/(k_s + v), the linearised law is
  ω = k_h·a·e_y − k_h·(a·d + 1)·ψ (ψ = θ − θ_path, e_y the path's offset to the robot's
  left), and with ė_y = −v·ψ, ψ̇ = ω under a zero-order hold a small error evolves as
  Φⁿ with Φ = [[1, −v·Ts], [0, 1]] + [[−v·Ts²/2], [Ts]]·[k_h·a, −k_h·(a·d + 1)];
* Hoffmann et al.'s law itself: at d = 0 and ψ = 0 the commanded heading offset is
  atan(k_e·e_y/(k_s + v)).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import stopping_reference

import linterp as L
from linterp.core import engine
from linterp.core.paths import RPP_DEFAULTS, PathState, PurePursuit, Stanley, project
from linterp.errors import LinterpError

TS = 0.1


def lateral(states, heading, x0, y0):
    """(e_y, ψ) of recorded states against the straight path through (x0, y0)."""
    x, y, th = states[:, 0, 0], states[:, 1, 0], states[:, 2, 0]
    left = -(x - x0) * np.sin(heading) + (y - y0) * np.cos(heading)
    return np.stack([-left, np.angle(np.exp(1j * (th - heading)))])


@pytest.mark.parametrize("k_e,k_s,k_h,d", [(0.5, 1.0, 2.0, 0.0), (2.5, 0.3, 5.0, 0.2),
                                           (1.0, 1.0, 1.0, 0.5)])  # fmt: skip
def test_straight_line_error_follows_the_linearisation(k_e, k_s, k_h, d):
    v, h = 0.4, 0.6
    ref = L.make_reference("line", TS, duration=12.0, speed=v, heading=h)
    e0 = np.array([3e-6, -2e-6])  # (e_y, ψ)
    ahead = 0.05  # start past the path's first point, inside segment 0
    pose0 = (ref.x[0] + ahead * np.cos(h) + e0[0] * np.sin(h),
             ref.y[0] + ahead * np.sin(h) - e0[0] * np.cos(h), h + e0[1])  # fmt: skip
    res = engine.simulate(Stanley(k_e, k_s, k_h, d, TS), L.Kinematic(), ref, pose0, 80)
    a = k_e / (k_s + v)
    Phi = np.array([[1.0, -v * TS], [0.0, 1.0]])
    Phi += np.array([[-v * TS * TS / 2], [TS]]) @ np.array([[k_h * a, -k_h * (a * d + 1)]])
    want = np.stack([np.linalg.matrix_power(Phi, n) @ e0 for n in range(81)], axis=1)
    got = lateral(res.states, h, ref.x[0], ref.y[0])
    np.testing.assert_allclose(got, want, rtol=0, atol=3e-9)  # 1e-3 of |e0|
    assert np.abs(np.linalg.eigvals(Phi)).max() < 1.0


def test_heading_command_is_hoffmanns_law():
    ref = L.make_reference("line", TS, duration=5.0, speed=0.5, heading=0.0)
    ctrl = Stanley([0.7, 2.5], [1.0, 0.2], [3.0, 1.0], [0.0, 0.0], TS)
    ey = 0.2  # the path 0.2 m to the robot's left
    pose = np.array([[0.3, 0.3], [-ey, -ey], [0.0, 0.0]])
    V, W, _ = ctrl.step(PathState(np.zeros(2)), pose, ref, 0)
    np.testing.assert_allclose(V, 0.5, rtol=1e-12)
    np.testing.assert_allclose(
        W, ctrl.k_h * np.arctan(ctrl.k_e * ey / (ctrl.k_s + 0.5)), rtol=1e-12
    )


def test_projection_is_the_nearest_point_ahead():
    ref = L.make_reference("circle", TS, radius=1.0, speed=0.3, duration=20.0)
    rng = np.random.default_rng(4)
    n = rng.integers(0, 150, 20)
    px = ref.x[n] + rng.normal(0, 0.05, 20)
    py = ref.y[n] + rng.normal(0, 0.05, 20)
    j, t, qx, qy = project(ref, px, py, np.maximum(n - 5, 0))
    # against a dense brute-force search of the same 50 segments
    for b in range(20):
        s = np.linspace(0, 1, 2001)
        best = np.inf
        for k in range(max(n[b] - 5, 0), min(max(n[b] - 5, 0) + 50, ref.x.size - 1)):
            cx = ref.x[k] + s * (ref.x[k + 1] - ref.x[k])
            cy = ref.y[k] + s * (ref.y[k + 1] - ref.y[k])
            best = min(best, np.hypot(cx - px[b], cy - py[b]).min())
        assert np.hypot(qx[b] - px[b], qy[b] - py[b]) <= best + 1e-12
        assert 0.0 <= t[b] <= 1.0


def test_follower_stops_at_the_end_of_a_stopping_path():
    ref = stopping_reference(TS, speed=0.3, heading=0.7, t_stop=3.0, duration=20.0)
    res = engine.simulate(Stanley(0.5, 1.0, 2.0, 0.1, TS), L.Kinematic(), ref, (0.0, 0.0, 0.7))
    end = np.array([ref.x[-1], ref.y[-1]])
    x, y, th = res.states[-1, :3, 0]
    front = np.array([x + 0.1 * np.cos(th), y + 0.1 * np.sin(th)])  # the projected point
    assert np.hypot(*(front - end)) < 1e-3
    assert abs(res.V[-1, 0]) < 1e-6


def test_stanley_refuses_a_negative_offset():
    with pytest.raises(LinterpError, match="d must be finite and >= 0"):
        Stanley(1.0, 1.0, 1.0, -0.1, TS)


# ------------------------------------------------------------------ pure pursuit and RPP


def plain(**kw):
    return PurePursuit(**(RPP_DEFAULTS | kw), Ts=TS)


def test_pursuit_curvature_is_two_y_over_l_squared():
    """A straight path y0 to the robot's left: the carrot lies where it crosses the circle
    of radius L_d, at y_L = y0, so κ = 2·y0/L_d² and ω = v·κ."""
    ref = L.make_reference("line", TS, duration=20.0, speed=0.4, heading=0.0)
    y0, Ld = 0.1, np.array([0.6, 1.3])
    pose = np.array([[2.0, 2.0], [-y0, -y0], [0.0, 0.0]])
    V, W, _ = plain(lookahead_dist=Ld).step(PathState(np.zeros(2)), pose, ref, 0)
    np.testing.assert_allclose(V, 0.4, rtol=1e-12)
    np.testing.assert_allclose(W, 0.4 * 2 * y0 / Ld**2, rtol=1e-12)


def test_pursuit_on_a_circle_commands_its_curvature():
    R, v = 1.5, 0.3
    ref = L.make_reference("circle", TS, radius=R, speed=v, duration=40.0)
    ctrl = plain(lookahead_dist=np.array([0.3, 0.8]))
    n = 40
    th = np.arctan2(ref.dy[n], ref.dx[n])
    pose = np.array([[ref.x[n]] * 2, [ref.y[n]] * 2, [th] * 2])
    V, W, _ = ctrl.step(PathState(np.full(2, n - 2.0)), pose, ref, n)
    # the carrot is on the chord polyline, not the circle: O((v·Ts/R)²) apart
    np.testing.assert_allclose(W, v / R, rtol=2e-3)


def test_rpp_regulation_and_lookahead_formulas():
    ctrl = PurePursuit.regulated(TS)
    v = np.array([0.5, 0.5, 0.5, 0.1])
    kappa = np.array([0.5, 2.0, 10.0, 5.0])  # R = 2, 0.5, 0.1, 0.2 m against r_min = 0.9
    want = [0.5, 0.5 * 0.5 / 0.9, 0.25, 0.1]  # unchanged; v·R/r_min; floored; ≤ v_path
    np.testing.assert_allclose(ctrl.regulate(v, kappa), want, rtol=1e-12)
    # L_d = clamp(lookahead_time·|v|, min_lookahead_dist, max_lookahead_dist)
    np.testing.assert_allclose(ctrl.lookahead(np.array([0.1, 0.4, 2.0])), [0.3, 0.6, 0.9])
    assert plain().lookahead(np.array([5.0]))[0] == RPP_DEFAULTS["lookahead_dist"]


def test_rpp_rotates_to_heading_on_the_spot():
    ref = L.make_reference("line", TS, duration=20.0, speed=0.4, heading=0.0)
    ctrl = PurePursuit.regulated(TS)
    pose = np.array([[2.0, 2.0], [0.0, 0.0], [2.0, -2.0]])  # facing away, either side
    V, W, _ = ctrl.step(PathState(np.zeros(2)), pose, ref, 0)
    np.testing.assert_array_equal(V, [0.0, 0.0])
    np.testing.assert_allclose(W, [-1.8, 1.8])


@pytest.mark.parametrize("Ld", [0.4, 1.0])
def test_pursuit_straight_line_error_follows_the_linearisation(Ld):
    """κ ≈ 2·(e_y − L_d·ψ)/L_d², so ψ̇ = (2v/L_d²)·e_y − (2v/L_d)·ψ and ė_y = −v·ψ."""
    v, h = 0.4, -0.4
    ref = L.make_reference("line", TS, duration=12.0, speed=v, heading=h)
    e0 = np.array([3e-6, -2e-6])
    pose0 = (ref.x[0] + 0.05 * np.cos(h) + e0[0] * np.sin(h),
             ref.y[0] + 0.05 * np.sin(h) - e0[0] * np.cos(h), h + e0[1])  # fmt: skip
    res = engine.simulate(plain(lookahead_dist=Ld), L.Kinematic(), ref, pose0, 60)
    Phi = np.array([[1.0, -v * TS], [0.0, 1.0]])
    Phi += np.array([[-v * TS * TS / 2], [TS]]) @ np.array([[2 * v / Ld**2, -2 * v / Ld]])
    want = np.stack([np.linalg.matrix_power(Phi, n) @ e0 for n in range(61)], axis=1)
    np.testing.assert_allclose(lateral(res.states, h, ref.x[0], ref.y[0]), want, rtol=0, atol=3e-9)
    assert np.abs(np.linalg.eigvals(Phi)).max() < 1.0


def test_pursuit_follower_stops_at_the_end_of_a_stopping_path():
    ref = stopping_reference(TS, speed=0.3, heading=0.7, t_stop=3.0, duration=15.0)
    for ctrl in (plain(), PurePursuit.regulated(TS)):
        res = engine.simulate(ctrl, L.Kinematic(), ref, (0.0, 0.0, 0.7))
        assert np.hypot(res.states[-1, 0, 0] - ref.x[-1], res.states[-1, 1, 0] - ref.y[-1]) < 0.02
        assert abs(res.V[-1, 0]) < 1e-9
