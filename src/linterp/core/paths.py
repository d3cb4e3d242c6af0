"""Path followers on the reference's geometric path: Stanley for a unicycle, and pure
pursuit with Nav2's regulations (Regulated Pure Pursuit).

A path follower sees the reference as a path, not as a clock: the polyline through the
samples z_ref,0..z_ref,N, with the reference's speed profile along it. Each step
projects a point of the robot onto that polyline: the nearest point of the segments
[z_j, z_j+1], j = i..i+PATH_WINDOW−1, with i the segment of the previous projection (the
only memory, so progress is monotone, as Nav2 prunes its path). On the projected segment
j the path has

* heading θ_path: the segment's direction (a segment of zero length: the reference's
  tangent at z_j, or, standing still, the robot's own heading, so that no heading error
  is made up);
* curvature κ_path = (ẋ ÿ − ẏ ẍ)/|q̇|³ of the reference at sample j, and speed v_path
  = |q̇| linear from sample j to j + 1 at the projection (0 where the reference stands
  still, so a follower stops at the path's end).

The compiled step is in ``native/csrc/linterp_trackers.c``, written operation by operation
like this file. docs/trackers.md gives the laws and their parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import LinterpError
from .baselines import SPEED_MIN
from .controllers import wrap_angle
from .gains import check_Ts
from .trackers import _broadcast
from .trajectories import Reference

__all__ = [
    "PATH_WINDOW",
    "PathState",
    "PurePursuit",
    "RPP_DEFAULTS",
    "RPP_SWITCHES",
    "Stanley",
    "lookahead_point",
    "project",
]

# segments searched ahead of the previous projection (5 s at Ts = 0.1 s)
PATH_WINDOW = 50
# squared segment length (m²) below which a segment has no direction
SEGMENT_MIN2 = 1e-18


class PathState(NamedTuple):
    """Memory of a path follower: the segment of the last projection (a float, as the C
    memory holds it)."""

    segment: np.ndarray  # shape (batch,)


def _at(a, j):
    """Sample j (batch,) of a reference column, shared (N + 1,) or per member (N + 1, B)."""
    a = np.asarray(a)
    return a[j] if a.ndim == 1 else a[j, np.arange(a.shape[1])]


def project(reference: Reference, px, py, segment):
    """(segment j, fraction t, projected x, y) of the nearest point of the segments j..j+W−1."""
    last = reference.x.shape[0] - 2  # the last segment
    i0 = np.clip(np.asarray(segment).astype(np.int64), 0, last)
    best = np.full(np.shape(px), np.inf)
    bj, bt = i0.copy(), np.zeros(np.shape(px))
    for k in range(PATH_WINDOW):
        j = np.minimum(i0 + k, last)
        ax, ay = _at(reference.x, j), _at(reference.y, j)
        dx, dy = _at(reference.x, j + 1) - ax, _at(reference.y, j + 1) - ay
        L2 = dx * dx + dy * dy
        long = L2 > SEGMENT_MIN2
        t = ((px - ax) * dx + (py - ay) * dy) / np.where(long, L2, 1.0)
        t = np.where(long, np.clip(t, 0.0, 1.0), 0.0)
        ex, ey = ax + t * dx - px, ay + t * dy - py
        d2 = ex * ex + ey * ey
        better = (i0 + k <= last) & (d2 < best)
        best, bj, bt = np.where(better, d2, best), np.where(better, j, bj), np.where(better, t, bt)
    ax, ay = _at(reference.x, bj), _at(reference.y, bj)
    dx, dy = _at(reference.x, bj + 1) - ax, _at(reference.y, bj + 1) - ay
    return bj, bt, ax + bt * dx, ay + bt * dy


def _speed(reference: Reference, j):
    v = np.hypot(_at(reference.dx, j), _at(reference.dy, j))
    return np.where(v > SPEED_MIN, v, 0.0)


def path_motion(reference: Reference, j, t, theta):
    """(θ_path, κ_path, v_path) at fraction t of segment j (module docstring); θ the
    robot's heading."""
    ax, ay = _at(reference.x, j), _at(reference.y, j)
    sx, sy = _at(reference.x, j + 1) - ax, _at(reference.y, j + 1) - ay
    dx, dy = _at(reference.dx, j), _at(reference.dy, j)
    v = np.hypot(dx, dy)
    moving = v > SPEED_MIN
    tangent = np.where(moving, np.arctan2(dy, dx), theta)
    heading = np.where(sx * sx + sy * sy > SEGMENT_MIN2, np.arctan2(sy, sx), tangent)
    num = dx * _at(reference.ddy, j) - dy * _at(reference.ddx, j)
    kappa = np.where(moving, num / np.where(moving, v * v * v, 1.0), 0.0)
    v0, v1 = _speed(reference, j), _speed(reference, j + 1)
    return heading, kappa, v0 + t * (v1 - v0)


@dataclass(frozen=True)
class Stanley:
    """Stanley for a unicycle (linterp's adaptation of Hoffmann et al. 2007; docs/trackers.md).

    The point d ahead of the axle, p_f = (x + d cos θ, y + d sin θ), is projected onto the
    path; e_y is the signed distance from p_f to the projection along the path's left
    normal (positive when the path lies to the robot's left), and

        θ_cmd = θ_path + atan2(k_e·e_y, k_s + |v|),
        ω = v·κ_path + k_h·wrap(θ_cmd − θ),     v = v_path.

    Parameters
    ----------
    k_e : 1/s, > 0, Hoffmann's gain k on the cross-track error.
    k_s : m/s, > 0, Hoffmann's softening speed (keeps the law finite at v = 0).
    k_h : 1/s, > 0, the heading loop's gain (Hoffmann's steering angle is set directly).
    d : m, >= 0, the projected point ahead of the axle (Hoffmann: the front axle).
    Ts : sampling period in seconds (zero-order hold).
    """

    k_e: np.ndarray
    k_s: np.ndarray
    k_h: np.ndarray
    d: np.ndarray
    Ts: float
    name: str = field(default="Stanley", compare=False)

    def __post_init__(self):
        k_e, k_s, k_h = _broadcast(("k_e", "k_s", "k_h"), (self.k_e, self.k_s, self.k_h))
        d = np.broadcast_to(np.atleast_1d(np.asarray(self.d, dtype=float)), k_e.shape).copy()
        if not (np.isfinite(d).all() and (d >= 0).all()):
            raise LinterpError(f"d must be finite and >= 0; got {d.tolist()}")
        check_Ts(self.Ts)
        for nm, a in (("k_e", k_e), ("k_s", k_s), ("k_h", k_h), ("d", d)):
            object.__setattr__(self, nm, a)

    @property
    def batch(self) -> int:
        return self.k_e.size

    def params(self) -> dict[str, np.ndarray]:
        return {"k_e": self.k_e, "k_s": self.k_s, "k_h": self.k_h, "d": self.d}

    def initial_state(self, pose: np.ndarray, reference: Reference) -> PathState:
        return PathState(np.zeros(self.batch))

    def step(self, state: PathState, pose: np.ndarray, reference: Reference, n: int):
        x, y, th = pose[0], pose[1], pose[2]
        px = x + self.d * np.cos(th)
        py = y + self.d * np.sin(th)
        j, t, qx, qy = project(reference, px, py, state.segment)
        heading, kappa, v = path_motion(reference, j, t, th)
        ey = -(qx - px) * np.sin(heading) + (qy - py) * np.cos(heading)
        cmd = heading + np.arctan2(self.k_e * ey, self.k_s + np.abs(v))
        W = v * kappa + self.k_h * wrap_angle(cmd - th)
        return v, W, PathState(j.astype(float))


# samples searched past the projection for the lookahead point
LOOKAHEAD_SAMPLES = 200
# Nav2's RegulatedPurePursuitController defaults (m, s, m, m, m, m/s, rad, rad/s)
RPP_DEFAULTS = {
    "lookahead_dist": 0.6,
    "lookahead_time": 1.5,
    "min_lookahead_dist": 0.3,
    "max_lookahead_dist": 0.9,
    "regulated_linear_scaling_min_radius": 0.9,
    "regulated_linear_scaling_min_speed": 0.25,
    "rotate_to_heading_min_angle": 0.785,
    "rotate_to_heading_angular_vel": 1.8,
}
RPP_SWITCHES = (
    "use_velocity_scaled_lookahead_dist",
    "use_regulated_linear_velocity_scaling",
    "use_rotate_to_heading",
)


def lookahead_point(reference: Reference, x, y, j, qx, qy, Ld):
    """The carrot: where the path, walked on from the projection (qx, qy) on segment j,
    first leaves the circle of radius L_d around (x, y) (the segment's intersection with
    the circle, Nav2's interpolation); the projection itself if it lies outside; the
    last sample searched if the path never leaves it."""
    last = reference.x.shape[0] - 1
    px, py = qx, qy
    cx, cy = qx, qy
    r2 = Ld * Ld
    found = (qx - x) * (qx - x) + (qy - y) * (qy - y) >= r2
    for k in range(1, LOOKAHEAD_SAMPLES + 1):
        i = np.minimum(j + k, last)
        zx, zy = _at(reference.x, i), _at(reference.y, i)
        ux, uy = zx - x, zy - y
        out = ~found & (j + k <= last) & (ux * ux + uy * uy >= r2)
        ax, ay = px - x, py - y
        dx, dy = zx - px, zy - py
        a = dx * dx + dy * dy
        b = 2.0 * (ax * dx + ay * dy)
        c = ax * ax + ay * ay - r2
        disc = np.maximum(b * b - 4.0 * a * c, 0.0)
        s = (-b + np.sqrt(disc)) / np.where(out, 2.0 * a, 1.0)
        cx = np.where(out, px + s * dx, np.where(found, cx, zx))
        cy = np.where(out, py + s * dy, np.where(found, cy, zy))
        found = found | out
        if found.all():  # the rest of the walk changes nothing
            break
        px, py = np.where(found, px, zx), np.where(found, py, zy)
    return cx, cy


@dataclass(frozen=True)
class PurePursuit:
    """Regulated Pure Pursuit (Macenski et al. 2023, Nav2), and plain pure pursuit with
    every regulation off (docs/trackers.md).

    With the carrot (:func:`lookahead_point`) at (x_L, y_L) in the robot frame,
    κ = 2·y_L/(x_L² + y_L²). The speed is the path's, v_path; with
    ``use_regulated_linear_velocity_scaling``, below the radius r_min
    (``regulated_linear_scaling_min_radius``) v ← v·R/r_min with R = 1/|κ|, floored at
    ``regulated_linear_scaling_min_speed`` but never above v_path. ω = v·κ. With
    ``use_rotate_to_heading`` and |atan2(y_L, x_L)| above ``rotate_to_heading_min_angle``
    the robot turns on the spot at ``rotate_to_heading_angular_vel``. L_d is
    ``lookahead_dist``, or with ``use_velocity_scaled_lookahead_dist``
    clamp(``lookahead_time``·|v_path|, ``min_lookahead_dist``, ``max_lookahead_dist``).

    Parameters: the floats of :data:`RPP_DEFAULTS` (arrays of shape (batch,) or
    scalars, > 0), the switches of :data:`RPP_SWITCHES` (booleans, shared), Ts.
    """

    lookahead_dist: np.ndarray
    lookahead_time: np.ndarray
    min_lookahead_dist: np.ndarray
    max_lookahead_dist: np.ndarray
    regulated_linear_scaling_min_radius: np.ndarray
    regulated_linear_scaling_min_speed: np.ndarray
    rotate_to_heading_min_angle: np.ndarray
    rotate_to_heading_angular_vel: np.ndarray
    Ts: float
    use_velocity_scaled_lookahead_dist: bool = False
    use_regulated_linear_velocity_scaling: bool = False
    use_rotate_to_heading: bool = False
    name: str = field(default="pure pursuit", compare=False)

    def __post_init__(self):
        names = tuple(RPP_DEFAULTS)
        arrs = _broadcast(names, [getattr(self, nm) for nm in names])
        for nm, a in zip(names, arrs, strict=True):
            object.__setattr__(self, nm, a)
        for nm in RPP_SWITCHES:
            object.__setattr__(self, nm, bool(getattr(self, nm)))
        check_Ts(self.Ts)

    @classmethod
    def regulated(cls, Ts: float, **params) -> PurePursuit:
        """Nav2's RPP: every regulation on, the defaults where ``params`` gives none."""
        kw = RPP_DEFAULTS | params
        return cls(**kw, Ts=Ts, use_velocity_scaled_lookahead_dist=True,
                   use_regulated_linear_velocity_scaling=True, use_rotate_to_heading=True,
                   name="RPP")  # fmt: skip

    @property
    def batch(self) -> int:
        return self.lookahead_dist.size

    def params(self) -> dict[str, np.ndarray]:
        return {nm: getattr(self, nm) for nm in RPP_DEFAULTS}

    def initial_state(self, pose: np.ndarray, reference: Reference) -> PathState:
        return PathState(np.zeros(self.batch))

    def lookahead(self, v):
        if not self.use_velocity_scaled_lookahead_dist:
            return self.lookahead_dist
        scaled = self.lookahead_time * np.abs(v)
        return np.minimum(np.maximum(scaled, self.min_lookahead_dist), self.max_lookahead_dist)

    def regulate(self, v, kappa):
        """The curvature regulation of the linear speed."""
        if not self.use_regulated_linear_velocity_scaling:
            return v
        r_min = self.regulated_linear_scaling_min_radius
        tight = np.abs(kappa) * r_min > 1.0  # R = 1/|κ| < r_min, without dividing by κ
        scaled = np.where(tight, v / np.where(tight, np.abs(kappa) * r_min, 1.0), v)
        return np.minimum(np.maximum(scaled, self.regulated_linear_scaling_min_speed), v)

    def step(self, state: PathState, pose: np.ndarray, reference: Reference, n: int):
        x, y, th = pose[0], pose[1], pose[2]
        j, t, qx, qy = project(reference, x, y, state.segment)
        _, _, v = path_motion(reference, j, t, th)
        cx, cy = lookahead_point(reference, x, y, j, qx, qy, self.lookahead(v))
        c, s = np.cos(th), np.sin(th)
        xL = c * (cx - x) + s * (cy - y)
        yL = -s * (cx - x) + c * (cy - y)
        d2 = xL * xL + yL * yL
        kappa = np.where(d2 > SEGMENT_MIN2, 2.0 * yL / np.where(d2 > SEGMENT_MIN2, d2, 1.0), 0.0)
        V = self.regulate(v, kappa)
        W = V * kappa
        if self.use_rotate_to_heading:
            angle = np.arctan2(yL, xL)
            turn = np.abs(angle) > self.rotate_to_heading_min_angle
            V = np.where(turn, 0.0, V)
            W = np.where(turn, np.sign(angle) * self.rotate_to_heading_angular_vel, W)
        return V, W, PathState(j.astype(float))
