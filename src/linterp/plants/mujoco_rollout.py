"""The MuJoCo Pioneer 3-AT stepped as one batch through ``mujoco.rollout``.

:class:`MujocoBatch` is the ``mujoco`` plant's batched stepping (``plant.stepping =
"rollout"``, the default). Per sampling period the closed loop computes every member's
(V, W) (the compiled controller step), and :meth:`MujocoBatch.step`

* applies the robot firmware of :mod:`linterp.plants.mujoco` to every member at once:
  clamp to (v_max, w_max), ramp the setpoints by accel·h and rot_accel·h per MuJoCo step,
  skid-steer mapping ω_L,R = (V_sp ∓ W_sp·b/2)/r to the 8 servo controls;
* tiles those controls over the Ts/h substeps, (batch, Ts/h, 8);
* advances every member with a persistent ``mujoco.rollout.Rollout`` per thread, one
  call per member (``skip_checks=True``, preallocated state arrays, an explicit
  ``nstep``), which carries MuJoCo's solver warm start exactly;
* reads the next state from the last substep.

Per-member plant variants (friction, chassis mass, wheel radius, geometric track) each
get their own ``MjModel``, built once with ``MjSpec`` (:func:`build_model`); rollout
takes a list of models of the same sizes, one per member.

The state array stays authoritative, as for the stepping loop: rows 0..6 as in
:mod:`linterp.plants.mujoco`, then MuJoCo's ``mjSTATE_FULLPHYSICS`` (time, qpos, qvel,
act) and ``nv`` rows of the solver warm start, MuJoCo's ``qacc_warmstart``. rollout
takes the warm start as an input (``initial_warmstart``) but returns only the
``mjSTATE_FULLPHYSICS`` state, and after a call each ``MjData`` holds only the last
member it stepped. So every member is one rollout call of its own, and its warm start is
read from that call's ``MjData``: the members are split over ``nthread`` threads (each
with its own ``Rollout`` and ``MjData``; rollout releases the GIL), and the batch equals
the stepping loop bit for bit over a closed loop (docs/mujoco.md).

Divergence: rollout stops a member's run at its first MuJoCo warning (a bad
acceleration resets the data) and repeats the last state; a member whose MuJoCo time
did not advance by Ts, or whose state is not finite, becomes NaN, which the engine
marks diverged.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from importlib import resources

import mujoco
import numpy as np
from mujoco import rollout as _mj_rollout

from ..errors import LinterpError
from .mujoco import start_speeds

__all__ = ["MujocoBatch", "build_model", "VARIANT_KEYS"]

# per-member physical parameters: each distinct row of them is one MjModel
VARIANT_KEYS = ("friction", "mass", "wheel_radius", "track")

_WHEELS = ("front_left", "rear_left", "front_right", "rear_right")
_LEFT = np.array([True, True, False, False])
_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
_N_HEAD = 7
NOMINAL_RADIUS = 0.111  # the firmware's wheel radius (data/p3at.xml)


def _xml() -> str:
    return resources.files("linterp").joinpath("data/p3at.xml").read_text()


def build_model(friction, mass, wheel_radius, track, *, kv, ki, torque_limit, armature,
                timestep, cone="elliptic"):  # fmt: skip
    """One MjModel of the P3-AT with these physical parameters, built with MjSpec.

    Friction (both the tyres and the floor: MuJoCo takes a pair's maximum), chassis
    mass (its box inertia follows), wheel radius (the collision cylinder; the chassis
    origin stays at axle height) and the geometric track (wheel centres at ±track/2).
    """
    spec = mujoco.MjSpec.from_string(_xml())
    spec.option.timestep = float(timestep)
    if cone == "pyramidal":
        spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.geom("floor").friction[0] = float(friction)
    spec.geom("chassis").mass = float(mass)
    spec.body("chassis").pos[2] = float(wheel_radius)
    for w in _WHEELS:
        g = spec.geom(w)
        g.friction[0] = float(friction)
        g.size[0] = float(wheel_radius)
        b = spec.body(w)
        b.pos[1] = math.copysign(0.5 * float(track), b.pos[1])
        j = spec.joint(w)
        j.armature = float(armature)
        j.actfrcrange = [-float(torque_limit), float(torque_limit)]
    for a in spec.actuators:
        if a.name.startswith("kv_"):  # force = kv·(ctrl − qvel)
            a.gainprm[0], a.biasprm[2] = float(kv), -float(kv)
        else:  # force = ki·(∫ctrl − qpos)
            a.gainprm[0], a.biasprm[1] = float(ki), -float(ki)
    return spec.compile()


def _rest_height(m) -> float:
    """Chassis height at rest on the floor (tyres sink slightly into the soft contact)."""
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=int(round(0.5 / m.opt.timestep)))
    return float(d.qpos[2])


def _member_rows(values: dict, B: int) -> np.ndarray:
    """(B, 4) per-member physical parameters from scalars or (B,) arrays."""
    cols = []
    for k in VARIANT_KEYS:
        v = np.atleast_1d(np.asarray(values[k], dtype=float))
        if v.size not in (1, B):
            raise LinterpError(f"plant.{k} has {v.size} values; the batch has {B} members")
        cols.append(np.broadcast_to(v, (B,)))
    return np.stack(cols, axis=1)


def _ramp(start, target, step, nsub):
    """(B, nsub) setpoints after each MuJoCo step of a ramp from ``start`` to ``target`` by
    at most ``step`` per MuJoCo step: s ← target if |target − s| ≤ step, else s ± step.

    Until it lands, the setpoint moves by the same ±step every MuJoCo step, so the path is
    a running sum; ``np.add.accumulate`` adds sequentially, giving the bits of the
    stepping loop's repeated additions."""
    inc = np.copysign(step, target - start)
    terms = np.empty((start.size, nsub + 1))
    terms[:, 0] = start
    terms[:, 1:] = inc[:, None]
    path = np.add.accumulate(terms, axis=1)  # path[:, k]: k steps of ±step from start
    # it lands at the first step k whose previous value lies within step of the target
    # (a target already met lands at once); NaN members never land and stay NaN
    landed = np.logical_or.accumulate(np.abs(target[:, None] - path[:, :-1]) <= step, axis=1)
    return np.where(landed, target[:, None], path[:, 1:])


def _yaw(q) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _positive_array(name, value) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.ndim != 1 or not (np.isfinite(v).all() and (v > 0).all()):
        raise LinterpError(f"plant.{name} must be finite numbers > 0; got {value!r}")
    return v


class MujocoBatch:
    """The P3-AT of :mod:`linterp.plants.mujoco`, every member stepped by one rollout call.

    ``friction``, ``mass``, ``wheel_radius`` and ``track`` are scalars (one model for the
    batch) or arrays of one value per member (one model per distinct member); the other
    parameters are shared and mean what they mean for :class:`~linterp.plants.mujoco.MujocoPioneer`.
    The firmware maps (V, W) to wheel speeds with the nominal radius 0.111 m and
    ``effective_track``, whatever the member's physical radius and track: a member's
    difference from the nominal robot is model uncertainty, as on a real robot.
    ``cone`` is MuJoCo's friction cone ("elliptic", the reference model, or
    "pyramidal"); ``nthread`` the rollout threads (results do not depend on it).
    """

    name = "mujoco"

    def __init__(self, friction=1.0, mass=12.0, wheel_radius=NOMINAL_RADIUS, track=0.394, *,
                 kv=3.5, ki=50.0, torque_limit=5.0, armature=0.05, timestep=0.002,
                 cone="elliptic", effective_track=0.711, v_max=0.75, w_max=1.745,
                 accel=0.3, rot_accel=1.745, nthread=1):  # fmt: skip
        self.members = {
            "friction": _positive_array("friction", friction),
            "mass": _positive_array("mass", mass),
            "wheel_radius": _positive_array("wheel_radius", wheel_radius),
            "track": _positive_array("track", track),
        }
        if cone not in ("elliptic", "pyramidal"):
            raise LinterpError(f"plant.cone must be 'elliptic' or 'pyramidal'; got {cone!r}")
        for k, v in dict(kv=kv, ki=ki, torque_limit=torque_limit, timestep=timestep,
                         effective_track=effective_track, v_max=v_max, w_max=w_max,
                         accel=accel, rot_accel=rot_accel).items():  # fmt: skip
            if _positive_array(k, v).size != 1:
                raise LinterpError(f"plant.{k} must be one number; got {v!r}")
        if not (float(timestep) <= 0.01 and float(armature) >= 0):
            raise LinterpError("plant.timestep must be in (0, 0.01] s and plant.armature >= 0")
        self.shared = dict(kv=float(kv), ki=float(ki), torque_limit=float(torque_limit),
                           armature=float(armature), timestep=float(timestep), cone=cone)  # fmt: skip
        self.effective_track, self.v_max, self.w_max = float(effective_track), v_max, w_max
        self.accel, self.rot_accel = float(accel), float(rot_accel)
        if isinstance(nthread, bool) or not isinstance(nthread, int | np.integer) or nthread < 1:
            raise LinterpError(f"plant.nthread must be an integer >= 1; got {nthread!r}")
        self.nthread = int(min(nthread, os.cpu_count() or 1))
        self._reset_cache()

    def _reset_cache(self):
        self._models: dict = {}  # member parameter row -> (MjModel, rest height)
        self._batch_key = None
        self._rollouts = None  # per thread: (Rollout, MjData), built on the first step

    def params(self) -> dict:
        out = {k: (v.tolist() if v.size > 1 else float(v[0])) for k, v in self.members.items()}
        out.update(self.shared, effective_track=self.effective_track, v_max=self.v_max)
        out.update(w_max=self.w_max, accel=self.accel, rot_accel=self.rot_accel)
        return out | {"nthread": self.nthread}

    def __getstate__(self):
        return self.params()

    def __setstate__(self, params):
        p = dict(params)
        self.__init__(*(p.pop(k) for k in VARIANT_KEYS), **p)

    @property
    def timestep(self) -> float:
        return self.shared["timestep"]

    @property
    def n_state(self) -> int:
        m = self._model_of(tuple(float(v[0]) for v in self.members.values()))[0]
        return _N_HEAD + mujoco.mj_stateSize(m, _FULL) + m.nv

    def _model_of(self, row: tuple):
        if row not in self._models:
            m = build_model(*row, **self.shared)
            self._models[row] = (m, _rest_height(m))
        return self._models[row]

    def _batch_models(self, B: int):
        """(models, rest heights) of the B members, cached for the batch size."""
        if self._batch_key != B:
            rows = _member_rows(self.members, B)
            got = [self._model_of(tuple(float(x) for x in r)) for r in rows]
            self._batch = ([g[0] for g in got], np.array([g[1] for g in got]))
            self._batch_key = B
        return self._batch

    # --- the plant interface ---

    def initial_state(self, pose, speeds=None):
        """As :meth:`MujocoPioneer.initial_state <linterp.plants.mujoco.MujocoPioneer.initial_state>`,
        with each member on its own model (rest height, wheel positions)."""
        pose, vel = start_speeds(pose, speeds, self.v_max, self.w_max)
        B = pose.shape[1]
        models, heights = self._batch_models(B)
        out = np.zeros((self.n_state, B))
        nfull = self.n_state - _N_HEAD - models[0].nv
        wl, wr = self.wheel_speeds(vel[0], vel[1])
        for b, m in enumerate(models):
            d = mujoco.MjData(m)
            x, y, th = pose[:, b]
            v, w = vel[:, b]
            d.qpos[:3] = (x, y, heights[b])
            d.qpos[3:7] = (math.cos(0.5 * th), 0.0, 0.0, math.sin(0.5 * th))
            d.qvel[:6] = (v * math.cos(th), v * math.sin(th), 0.0, 0.0, 0.0, w)
            d.qvel[6:10] = np.where(_LEFT, wl[b], wr[b])  # wheel dofs follow the free joint
            d.act[:] = d.qpos[7:11]
            out[:_N_HEAD, b] = (x, y, th, v, w, v, w)
            buf = np.empty(nfull)
            mujoco.mj_getState(m, d, buf, _FULL)
            out[_N_HEAD : _N_HEAD + nfull, b] = buf  # warm start rows: zero, as after a reset
        return out

    def wheel_speeds(self, V, W):
        """Skid-steer mapping (V, W) → (ω_left, ω_right) in rad/s (nominal radius)."""
        half = 0.5 * self.effective_track * np.asarray(W, dtype=float)
        V = np.asarray(V, dtype=float)
        return (V - half) / NOMINAL_RADIUS, (V + half) / NOMINAL_RADIUS

    def _controls(self, vs, ws, vt, wt, nsub):
        """(controls (B, nsub, 8), final setpoints): the firmware ramp, one MuJoCo step per
        setpoint change, in the stepping loop's arithmetic (so the same numbers)."""
        h = self.timestep
        V = _ramp(vs, vt, self.accel * h, nsub)
        W = _ramp(ws, wt, self.rot_accel * h, nsub)
        half = 0.5 * self.effective_track * W
        wl, wr = (V - half) / NOMINAL_RADIUS, (V + half) / NOMINAL_RADIUS
        ctrl = np.stack([wl, wl, wr, wr, wl, wl, wr, wr], axis=2)
        return ctrl, V[:, -1].copy(), W[:, -1].copy()

    def _ctrl_row(self, vs, ws):
        wl, wr = self.wheel_speeds(vs, ws)
        return np.stack([wl, wl, wr, wr, wl, wl, wr, wr], axis=1)

    def _start_threads(self, models):
        if not hasattr(_mj_rollout, "Rollout"):
            raise LinterpError(
                f"plant.stepping = 'rollout' needs mujoco.rollout.Rollout (MuJoCo "
                f"{mujoco.__version__} has none); use plant.stepping = 'loop'"
            )
        # one pool-less Rollout (nthread = 0: it runs on its calling thread) and one
        # MjData per thread of ours
        self._rollouts = [_mj_rollout.Rollout(nthread=0) for _ in range(self.nthread)]
        self._datas = [mujoco.MjData(models[0]) for _ in range(self.nthread)]
        self._pool = ThreadPoolExecutor(self.nthread) if self.nthread > 1 else None

    def _roll_members(self, t, members, models, init, warm, ctrl):
        """Members ``members`` one rollout call each, on thread ``t``'s Rollout and MjData;
        each member's final warm start is read from the MjData its call leaves."""
        roll, d = self._rollouts[t], self._datas[t]
        nsub = ctrl.shape[1]
        for b in members:
            roll.rollout([models[b]], [d], init[b : b + 1], ctrl[b : b + 1], control_spec=_CTRL,
                         skip_checks=True, nstep=nsub, initial_warmstart=warm[b : b + 1],
                         state=self._out[b : b + 1], sensordata=self._sens[b : b + 1])  # fmt: skip
            self._warm[b] = d.qacc_warmstart

    def _advance(self, models, init, warm, ctrl):
        """Every member from (init, warm) under ctrl: ((B, nsub, nfull) states, (B, nv)
        final warm starts), in the preallocated buffers."""
        B, nsub = ctrl.shape[:2]
        if self._rollouts is None:
            self._start_threads(models)
        key = (B, nsub)
        if getattr(self, "_buf_key", None) != key:
            self._out = np.empty((B, nsub, init.shape[1]))
            self._sens = np.empty((B, nsub, 0))
            self._warm = np.empty((B, models[0].nv))
            self._buf_key = key
        # rollout's skip_checks path reads and writes raw C-contiguous float64 buffers
        init, warm, ctrl = (np.ascontiguousarray(a, dtype=float) for a in (init, warm, ctrl))
        if self._pool is None:
            self._roll_members(0, range(B), models, init, warm, ctrl)
        else:
            T = self.nthread
            jobs = [self._pool.submit(self._roll_members, t, range(t, B, T), models, init,
                                      warm, ctrl) for t in range(T)]  # fmt: skip
            for j in jobs:
                j.result()
        return self._out, self._warm

    def step(self, state, V, W, n, Ts):
        h = self.timestep
        nsub = int(round(Ts / h))
        if nsub < 1 or abs(nsub * h - Ts) > 1e-9 * max(Ts, 1.0):
            raise LinterpError(f"Ts={Ts} s must be a whole multiple of plant.timestep={h} s")
        B = state.shape[1]
        models, _ = self._batch_models(B)
        nv = models[0].nv
        nfull = state.shape[0] - _N_HEAD - nv
        V = np.clip(np.broadcast_to(np.asarray(V, dtype=float), (B,)), -self.v_max, self.v_max)
        W = np.clip(np.broadcast_to(np.asarray(W, dtype=float), (B,)), -self.w_max, self.w_max)
        good = np.isfinite(state).all(axis=0)
        if not good.any():
            return np.full_like(state, np.nan)
        # a diverged (NaN) member is rolled out from a finite stand-in and reset to NaN after
        src = np.where(good, np.arange(B), int(np.argmax(good)))
        phys = np.ascontiguousarray(state[_N_HEAD:, src].T)
        vs, ws = state[5, src], state[6, src]
        ctrl, vs, ws = self._controls(vs, ws, V[src], W[src], nsub)
        out, warm = self._advance(models, phys[:, :nfull].copy(), phys[:, nfull:].copy(), ctrl)
        return self._read(state, out, warm, phys, vs, ws, good, nsub)

    def _read(self, state, out, warm, phys, vs, ws, good, nsub):
        """The next state (n_state, B) from the rollout's last substep and the members'
        final warm starts."""
        h = self.timestep
        last = out[:, -1]
        nxt = np.empty_like(state)
        nxt[_N_HEAD : _N_HEAD + last.shape[1]] = last.T
        nxt[_N_HEAD + last.shape[1] :] = warm.T
        th_prev = state[2]
        for b in range(state.shape[1]):
            q = last[b, 4:8]
            th = th_prev[b] + math.remainder(_yaw(q) - th_prev[b], 2.0 * math.pi)
            c, s = math.cos(th), math.sin(th)
            nxt[:_N_HEAD, b] = (last[b, 1], last[b, 2], th,
                                last[b, 12] * c + last[b, 13] * s, last[b, 17], vs[b], ws[b])  # fmt: skip
        # rollout stopped at a MuJoCo warning (a bad acceleration resets the data): the
        # member's time did not advance by Ts
        advanced = np.abs(last[:, 0] - (phys[:, 0] + nsub * h)) < 0.5 * h
        ok = good & advanced & np.isfinite(nxt).all(axis=0)
        nxt[:, ~ok] = np.nan
        return nxt
