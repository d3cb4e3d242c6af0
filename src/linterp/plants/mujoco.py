"""A physics plant: the skid-steer Pioneer 3-AT simulated by MuJoCo (optional extra).

The paper's Sec. 5 robot is a four-wheel skid-steer Pioneer 3-AT, while its controller
assumes the unicycle of eq. (1). The mismatch — tyres that slide sideways when the robot
turns, the robot's own wheel-velocity loop, the inertia of 14 kg — is the uncertainty
E_n of eq. (18) that the integrators of Sec. 3 are meant to cancel. :class:`MujocoPioneer`
puts a physics model of that robot (``data/p3at.xml``, every number's source in its
comments) behind linterp's plant interface, so every controller, experiment and tuning
command can drive it by name (``make_plant("mujoco", ...)``).

How the plant interface is honoured
-----------------------------------
The state array is authoritative; MuJoCo's ``MjData`` objects are scratch buffers. Each
column of the state (n_state, batch) holds one run::

    row 0..2   x, y, θ  of the chassis origin (midpoint of the wheel centres), θ unwrapped
    row 3, 4   v, ω     forward speed along the heading (m/s) and yaw rate (rad/s)
    row 5, 6   V_sp, W_sp   the robot firmware's ramped velocity setpoints (see below)
    row 7..    MuJoCo's physics state of that run: qpos, qvel, act (the servos'
               integrators) and qacc_warmstart (``mjSTATE_PHYSICS | mjSTATE_WARMSTART``)

``step`` loads each column into one ``MjData`` (``mj_setState``), simulates Ts and reads
the column back, so a step is a pure function of (state, V, W): the engine's freezing of
diverged runs (``np.where(active, new, old)``) and batch == singles hold exactly, and the
plant object carries nothing between calls but its cached model and buffers (both are
dropped on pickling and rebuilt lazily, so joblib workers can receive the plant).

Between samples the command is held (zero-order hold) while MuJoCo steps at its own
``timestep``. Like the real robot's firmware (and MobileSim), the commanded (V, W) is
clamped to (v_max, w_max) and the setpoints ramp toward it at ``accel`` and ``rot_accel``;
the skid-steer mapping then gives the wheel speeds

    ω_left = (V_sp − W_sp·b/2) / r,   ω_right = (V_sp + W_sp·b/2) / r,

b = ``effective_track``, r the wheel radius. With b the geometric track the robot turns
slower than commanded (the tyres slide); :func:`calibrate_effective_track` fits b so that
pure-turn commands are met, as the real robot's firmware is calibrated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

try:
    import mujoco
except ImportError as exc:  # make_plant turns this into a one-line LinterpError
    raise ImportError(
        "plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
    ) from exc

from ..errors import LinterpError

__all__ = [
    "MujocoPioneer",
    "CalibrationResult",
    "calibrate_effective_track",
    "measure_yaw_ratio",
    "GEOMETRIC_TRACK",
    "WHEELBASE",
    "WHEEL_RADIUS",
    "DEFAULT_EFFECTIVE_TRACK",
]

# Geometry as written in data/p3at.xml (sources there): wheel centres at (±0.1345, ±0.197) m.
GEOMETRIC_TRACK = 0.394
WHEELBASE = 0.269
WHEEL_RADIUS = 0.111

# calibrate_effective_track() at the default parameters (friction 1, 12 kg, 2 ms, pure
# turns of 0.25/0.5/1 rad/s): geometric track / measured yaw-rate ratio ≈ 0.394 / 0.555.
# tests/test_mujoco.py re-derives it and fails if this constant is stale.
DEFAULT_EFFECTIVE_TRACK = 0.711

_STATE_SPEC = int(mujoco.mjtState.mjSTATE_PHYSICS) | int(mujoco.mjtState.mjSTATE_WARMSTART)
_N_HEAD = 7  # x, y, θ, v, ω, V_sp, W_sp
_BAD_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
    )
)
_EXTRA_DEFAULTS = {"stepping": "rollout", "cone": "elliptic", "nthread": 1}
_WHEELS = ("front_left", "rear_left", "front_right", "rear_right")
_LEFT = np.array([True, True, False, False])


def _model_xml() -> str:
    return resources.files("linterp").joinpath("data/p3at.xml").read_text()


def _positive(name, value):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise LinterpError(f"plant.{name} must be a finite number > 0; got {value!r}")
    return v


def _yaw(quat) -> float:
    """Heading of the chassis x axis projected on the floor, from a (w, x, y, z) quaternion."""
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def start_speeds(pose, speeds, v_max: float, w_max: float) -> tuple[np.ndarray, np.ndarray]:
    """The starting pose, shape (3, batch), and the (v, w) the robot starts with, clipped
    to the command limits (zeros where ``speeds`` is None)."""
    pose = np.asarray(pose, dtype=float)
    if pose.ndim != 2 or pose.shape[0] != 3:
        raise LinterpError(f"pose must have shape (3, batch); got {pose.shape}")
    vel = np.zeros((2, pose.shape[1]))
    if speeds is not None:
        vel += np.asarray(speeds, dtype=float).reshape(2, -1)
    vel[0] = np.clip(vel[0], -v_max, v_max)
    vel[1] = np.clip(vel[1], -w_max, w_max)
    return pose, vel


class MujocoPioneer:
    """Skid-steer Pioneer 3-AT in MuJoCo, behind linterp's plant interface (module docstring).

    Parameters (all overridable from a config, e.g. ``--set plant.friction=0.6``)
    ----------
    friction : tyre–floor sliding friction coefficient (both geoms; default 1, the ROS
        description's μ).
    mass : chassis mass in kg (default 12, the datasheet weight; wheels add 4 × 0.5 kg).
        The chassis inertia scales with it.
    kv, ki : proportional (N m s/rad) and integral (N m/rad) gains of each wheel's PI
        velocity servo, standing in for the robot's internal PID loop.
    torque_limit : per-wheel actuator torque limit, N m.
    armature : reflected motor inertia per wheel, kg m².
    timestep : MuJoCo's integration step in s; Ts must be a whole multiple of it.
    effective_track : b of the skid-steer mapping in m (default: calibrated at the
        default parameters; GEOMETRIC_TRACK for the uncalibrated robot).
    v_max, w_max, accel, rot_accel : firmware limits on the commanded speeds and on the
        setpoint ramps (defaults those of the ``pioneer`` plant, docs/reproduction.md).
    """

    name = "mujoco"

    def __init__(
        self,
        friction: float = 1.0,
        mass: float = 12.0,
        kv: float = 3.5,
        ki: float = 50.0,
        torque_limit: float = 5.0,
        armature: float = 0.05,
        timestep: float = 0.002,
        effective_track: float = DEFAULT_EFFECTIVE_TRACK,
        v_max: float = 0.75,
        w_max: float = 1.745,
        accel: float = 0.3,
        rot_accel: float = 1.745,
        stepping: str = "rollout",
        cone: str = "elliptic",
        nthread: int = 1,
    ):
        self.friction = _positive("friction", friction)
        self.mass = _positive("mass", mass)
        self.kv = _positive("kv", kv)
        self.ki = _positive("ki", ki)
        self.torque_limit = _positive("torque_limit", torque_limit)
        self.armature = float(armature)
        if not (math.isfinite(self.armature) and self.armature >= 0):
            raise LinterpError(f"plant.armature must be a finite number >= 0; got {armature!r}")
        self.timestep = _positive("timestep", timestep)
        if self.timestep > 0.01:
            raise LinterpError(f"plant.timestep must be in (0, 0.01] s; got {timestep!r}")
        self.effective_track = _positive("effective_track", effective_track)
        self.v_max = _positive("v_max", v_max)
        self.w_max = _positive("w_max", w_max)
        self.accel = _positive("accel", accel)
        self.rot_accel = _positive("rot_accel", rot_accel)
        if stepping not in ("rollout", "loop"):
            raise LinterpError(f"plant.stepping must be 'rollout' or 'loop'; got {stepping!r}")
        if cone not in ("elliptic", "pyramidal"):
            raise LinterpError(f"plant.cone must be 'elliptic' or 'pyramidal'; got {cone!r}")
        if stepping == "loop" and cone != "elliptic":
            raise LinterpError("plant.cone = 'pyramidal' needs plant.stepping = 'rollout'")
        self.stepping, self.cone = stepping, cone
        self.nthread = nthread
        self._batched = self._make_batch() if stepping == "rollout" else None
        self._model = None
        self._pool: list = []

    def _make_batch(self):
        from .mujoco_rollout import MujocoBatch

        p = self.params()
        shared = {k: p[k] for k in ("kv", "ki", "torque_limit", "armature", "timestep")}
        limits = {k: p[k] for k in ("effective_track", "v_max", "w_max", "accel", "rot_accel")}
        return MujocoBatch(self.friction, self.mass, WHEEL_RADIUS, GEOMETRIC_TRACK, **shared,
                           **limits, cone=self.cone, nthread=self.nthread)  # fmt: skip

    # --- construction of the MuJoCo objects (lazy: workers build them on first use) ---

    def params(self) -> dict:
        keys = (
            "friction mass kv ki torque_limit armature timestep effective_track "
            "v_max w_max accel rot_accel"
        ).split()
        out = {k: getattr(self, k) for k in keys}
        # left out at their defaults: a default plant's parameters keep their former keys
        extra = {"stepping": self.stepping, "cone": self.cone, "nthread": self.nthread}
        return out | {k: v for k, v in extra.items() if v != _EXTRA_DEFAULTS[k]}

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"MujocoPioneer({inner})"

    def __getstate__(self):
        return self.params()

    def __setstate__(self, params):
        self.__init__(**params)

    def __eq__(self, other):
        return isinstance(other, MujocoPioneer) and self.params() == other.params()

    __hash__ = None

    @property
    def model(self):
        if self._model is None:
            self._model = self._build_model()
            self._rest_height = self._settle()
        return self._model

    def _build_model(self):
        m = mujoco.MjModel.from_xml_string(_model_xml())
        m.opt.timestep = self.timestep
        m.geom_friction[:, 0] = self.friction  # MuJoCo combines a pair's friction by max
        chassis = m.body("chassis").id
        scale = self.mass / m.body_mass[chassis]
        m.body_mass[chassis] = self.mass
        m.body_inertia[chassis] *= scale
        self._wheel_dofs = np.array([m.joint(w).dofadr[0] for w in _WHEELS])
        self._wheel_qpos = np.array([m.joint(w).qposadr[0] for w in _WHEELS])
        for w in _WHEELS:
            j = m.joint(w).id
            m.dof_armature[m.jnt_dofadr[j]] = self.armature
            m.jnt_actfrcrange[j] = (-self.torque_limit, self.torque_limit)
        for i in range(4):  # velocity servos: force = kv·(ctrl − qvel)
            m.actuator_gainprm[i, 0] = self.kv
            m.actuator_biasprm[i, 2] = -self.kv
        for i in range(4, 8):  # intvelocity servos: force = ki·(∫ctrl − qpos)
            m.actuator_gainprm[i, 0] = self.ki
            m.actuator_biasprm[i, 1] = -self.ki
        mujoco.mj_setConst(m, mujoco.MjData(m))
        return m

    def _settle(self) -> float:
        """Chassis height at rest on the floor (tyres sink slightly into the soft contact)."""
        m = self._model
        d = mujoco.MjData(m)
        mujoco.mj_step(m, d, nstep=int(round(0.5 / self.timestep)))
        return float(d.qpos[2])

    @property
    def n_state(self) -> int:
        if self._batched is not None:
            return self._batched.n_state
        return _N_HEAD + mujoco.mj_stateSize(self.model, _STATE_SPEC)

    def _data(self, batch: int):
        m = self.model
        while len(self._pool) < batch:
            self._pool.append(mujoco.MjData(m))
        return self._pool[:batch]

    def wheel_speeds(self, V, W):
        """Skid-steer mapping (V, W) → (ω_left, ω_right) in rad/s, with the effective track."""
        half = 0.5 * self.effective_track * np.asarray(W, dtype=float)
        V = np.asarray(V, dtype=float)
        return (V - half) / WHEEL_RADIUS, (V + half) / WHEEL_RADIUS

    def _ctrl(self, d, V, W):
        wl, wr = self.wheel_speeds(V, W)
        c = np.where(_LEFT, wl, wr)
        d.ctrl[:4] = c
        d.ctrl[4:] = c

    # --- the plant interface ---

    def initial_state(self, pose, speeds=None):
        if self._batched is not None:
            return self._batched.initial_state(pose, speeds)
        pose, vel = start_speeds(pose, speeds, self.v_max, self.w_max)
        B = pose.shape[1]
        m = self.model
        out = np.empty((self.n_state, B))
        buf = np.empty(self.n_state - _N_HEAD)
        for b, d in enumerate(self._data(B)):
            mujoco.mj_resetData(m, d)
            x, y, th = pose[:, b]
            v, w = vel[:, b]
            d.qpos[:3] = (x, y, self._rest_height)
            d.qpos[3:7] = (math.cos(0.5 * th), 0.0, 0.0, math.sin(0.5 * th))
            # already moving: chassis velocity (world frame) and yaw rate (body frame),
            # wheels spinning at the servo setpoints, servo integrators at zero lag
            d.qvel[:6] = (v * math.cos(th), v * math.sin(th), 0.0, 0.0, 0.0, w)
            wl, wr = self.wheel_speeds(v, w)
            d.qvel[self._wheel_dofs] = np.where(_LEFT, wl, wr)
            d.act[:] = d.qpos[self._wheel_qpos]
            out[:_N_HEAD, b] = (x, y, th, v, w, v, w)
            mujoco.mj_getState(m, d, buf, _STATE_SPEC)
            out[_N_HEAD:, b] = buf
        return out

    def step(self, state, V, W, n, Ts):
        if self._batched is not None:
            return self._batched.step(state, V, W, n, Ts)
        m = self.model
        h = self.timestep
        nsub = int(round(Ts / h))
        if nsub < 1 or abs(nsub * h - Ts) > 1e-9 * max(Ts, 1.0):
            raise LinterpError(f"Ts={Ts} s must be a whole multiple of plant.timestep={h} s")
        B = state.shape[1]
        V = np.clip(np.broadcast_to(np.asarray(V, dtype=float), (B,)), -self.v_max, self.v_max)
        W = np.clip(np.broadcast_to(np.asarray(W, dtype=float), (B,)), -self.w_max, self.w_max)
        dv, dw = self.accel * h, self.rot_accel * h
        out = np.empty_like(state)
        buf = np.empty(self.n_state - _N_HEAD)
        for b, d in enumerate(self._data(B)):
            col = state[:, b]
            if not np.isfinite(col).all():
                out[:, b] = np.nan
                continue
            mujoco.mj_setState(m, d, np.ascontiguousarray(col[_N_HEAD:]), _STATE_SPEC)
            for w in _BAD_WARNINGS:
                d.warning[w].number = 0
            vs, ws = float(col[5]), float(col[6])
            vt, wt = float(V[b]), float(W[b])
            # firmware ramp: one MuJoCo step per setpoint change, then the rest at once
            k = 0
            while k < nsub and (vs != vt or ws != wt):
                # land exactly on the target (vs + (vt − vs) may miss it by an ulp)
                vs = vt if abs(vt - vs) <= dv else vs + math.copysign(dv, vt - vs)
                ws = wt if abs(wt - ws) <= dw else ws + math.copysign(dw, wt - ws)
                self._ctrl(d, vs, ws)
                mujoco.mj_step(m, d)
                k += 1
            if k < nsub:
                self._ctrl(d, vs, ws)
                mujoco.mj_step(m, d, nstep=nsub - k)
            if any(d.warning[w].number for w in _BAD_WARNINGS):
                out[:, b] = np.nan  # MuJoCo reset the data: the run diverged
                continue
            th_prev = col[2]
            th = th_prev + math.remainder(_yaw(d.qpos[3:7]) - th_prev, 2.0 * math.pi)
            c, s = math.cos(th), math.sin(th)
            out[:_N_HEAD, b] = (
                d.qpos[0],
                d.qpos[1],
                th,
                d.qvel[0] * c + d.qvel[1] * s,
                d.qvel[5],
                vs,
                ws,
            )
            mujoco.mj_getState(m, d, buf, _STATE_SPEC)
            out[_N_HEAD:, b] = buf
        return out


@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`calibrate_effective_track` measured.

    ``ratio_geometric`` and ``ratio_calibrated`` are measured / commanded yaw rate for
    each of ``rates`` with the geometric and the fitted effective track.
    """

    effective_track: float
    geometric_track: float
    rates: tuple
    ratio_geometric: tuple
    ratio_calibrated: tuple
    iterations: int


def measure_yaw_ratio(
    plant: MujocoPioneer, rates, V: float = 0.0, duration: float = 4.0, Ts: float = 0.1
):
    """Steady-state measured / commanded yaw rate for constant (V, W) commands, one run per W.

    The robot starts at rest; the mean yaw rate over the second half of ``duration`` is
    the steady state (the setpoint ramp takes W/rot_accel ≤ 1 s).
    """
    rates = np.asarray(rates, dtype=float)
    B = rates.size
    state = plant.initial_state(np.zeros((3, B)))
    n = int(round(duration / Ts))
    th_half = None
    for i in range(n):
        if i == n // 2:
            th_half = state[2].copy()
        state = plant.step(state, np.full(B, V), rates, i, Ts)
    rate = (state[2] - th_half) / ((n - n // 2) * Ts)
    return rate / rates


def calibrate_effective_track(
    plant: MujocoPioneer | None = None,
    rates=(0.25, 0.5, 1.0),
    duration: float = 4.0,
    tol: float = 0.002,
    max_iter: int = 8,
    **params,
) -> CalibrationResult:
    """Fit the skid-steer mapping's effective track so that pure turns meet the command.

    Commands V = 0, W ∈ ``rates`` and measures the steady yaw rate ω. Starting from the
    geometric track, iterates b ← b·W/ω (with ω/W averaged over the rates) until the mean
    ratio is within ``tol`` of 1: the yaw rate is close to proportional to b because the
    servos hold the wheel speeds (V ± W·b/2)/r. ``plant`` (or ``params`` for a new one)
    gives every other parameter; its own effective_track is ignored.
    """
    base = (plant.params() if plant is not None else {}) | params
    rates = tuple(float(r) for r in rates)
    if not rates or any(not (math.isfinite(r) and r > 0) for r in rates):
        raise LinterpError(f"rates must be finite yaw rates > 0 rad/s; got {rates!r}")
    base["effective_track"] = GEOMETRIC_TRACK
    geometric = measure_yaw_ratio(MujocoPioneer(**base), rates, duration=duration)
    b, ratio, it = GEOMETRIC_TRACK, geometric, 0
    while abs(ratio.mean() - 1.0) > tol and it < max_iter:
        b = b / ratio.mean()
        base["effective_track"] = b
        ratio = measure_yaw_ratio(MujocoPioneer(**base), rates, duration=duration)
        it += 1
    return CalibrationResult(
        effective_track=float(b),
        geometric_track=GEOMETRIC_TRACK,
        rates=rates,
        ratio_geometric=tuple(float(r) for r in geometric),
        ratio_calibrated=tuple(float(r) for r in ratio),
        iterations=it,
    )
