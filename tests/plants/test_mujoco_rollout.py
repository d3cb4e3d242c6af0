"""The MuJoCo plant's batched stepping (mujoco.rollout) against stepping loops."""

import math

import numpy as np
import pytest

mujoco = pytest.importorskip(
    "mujoco", reason="plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
)

from linterp import LinearInterpolation, sinusoid  # noqa: E402
from linterp.core.engine import simulate  # noqa: E402
from linterp.plants.mujoco import MujocoPioneer  # noqa: E402
from linterp.plants.mujoco_rollout import MujocoBatch, build_model  # noqa: E402

Ts = 0.1
FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
NFULL = 26  # time, qpos (11), qvel (10), act (4)


def _commands(n, B, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.3, 0.6, (n, B)), rng.uniform(-1.0, 1.0, (n, B))


def _start(B):
    pose = np.array([np.linspace(0.0, 1.0, B), np.linspace(0.0, 0.5, B), np.linspace(-2, 3, B)])
    speeds = np.array([np.linspace(0.0, 0.4, B), np.linspace(0.0, -0.3, B)])
    return pose, speeds


def _reference_step(plant: MujocoBatch, m, col, V, W):
    """One sample of one member by plain mj_step calls: the firmware ramp written as in
    the stepping loop, the warm start from the state's rows, the same read-out."""
    h = plant.timestep
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, np.ascontiguousarray(col[7 : 7 + NFULL]), FULL)
    d.qacc_warmstart[:] = col[7 + NFULL :]
    vs, ws = float(col[5]), float(col[6])
    vt = min(max(V, -plant.v_max), plant.v_max)
    wt = min(max(W, -plant.w_max), plant.w_max)
    dv, dw = plant.accel * h, plant.rot_accel * h
    for _ in range(int(round(Ts / h))):
        vs = vt if abs(vt - vs) <= dv else vs + math.copysign(dv, vt - vs)
        ws = wt if abs(wt - ws) <= dw else ws + math.copysign(dw, wt - ws)
        half = 0.5 * plant.effective_track * ws
        wl, wr = (vs - half) / 0.111, (vs + half) / 0.111
        d.ctrl[:] = (wl, wl, wr, wr, wl, wl, wr, wr)
        mujoco.mj_step(m, d)
    w, x, y, z = d.qpos[3:7]
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    th = col[2] + math.remainder(yaw - col[2], 2.0 * math.pi)
    v = d.qvel[0] * math.cos(th) + d.qvel[1] * math.sin(th)
    full = np.empty(NFULL)
    mujoco.mj_getState(m, d, full, FULL)
    return np.concatenate([[d.qpos[0], d.qpos[1], th, v, d.qvel[5], vs, ws], full,
                           d.qacc_warmstart])  # fmt: skip


def test_rollout_equals_plain_mj_step_calls_bit_for_bit():
    """Controls, ramp, substeps, warm start and read-out of the batched step are those of
    plain mj_step calls on each member, per-member models included."""
    plant = MujocoBatch(friction=[1.0, 0.6, 0.8], mass=[12.0, 16.0, 12.0],
                        wheel_radius=[0.111, 0.111, 0.105], track=[0.394, 0.394, 0.42])  # fmt: skip
    pose, speeds = _start(3)
    state = plant.initial_state(pose, speeds)
    models, _ = plant._batch_models(3)
    V, W = _commands(6, 3)
    for n in range(6):
        got = plant.step(state, V[n], W[n], n, Ts)
        want = [_reference_step(plant, models[b], state[:, b], V[n, b], W[n, b]) for b in range(3)]
        np.testing.assert_array_equal(got, np.stack(want, axis=1))
        state = got


def test_first_sample_equals_the_stepping_loop_bit_for_bit():
    """From a fresh state both stepping paths start from a zero warm start, so their first
    sample agrees exactly: the MjSpec model, the controls and the ramp are the loop's."""
    pose, speeds = _start(4)
    loop, batch = MujocoPioneer(stepping="loop"), MujocoPioneer()
    s_loop, s_batch = loop.initial_state(pose, speeds), batch.initial_state(pose, speeds)
    np.testing.assert_array_equal(s_loop[:7], s_batch[:7])
    np.testing.assert_array_equal(s_loop[7:32], s_batch[8:33])  # qpos, qvel, act
    V, W = _commands(1, 4)
    a, b = loop.step(s_loop, V[0], W[0], 0, Ts), batch.step(s_batch, V[0], W[0], 0, Ts)
    np.testing.assert_array_equal(a[:7], b[:7])
    np.testing.assert_array_equal(a[7:32], b[8:33])


def test_per_member_variants_equal_their_single_runs_and_threads_do_not_matter():
    variants = dict(friction=[1.0, 0.5, 1.0, 0.8], mass=[12.0, 12.0, 18.0, 10.0],
                    wheel_radius=[0.111, 0.111, 0.111, 0.12], track=[0.394, 0.394, 0.394, 0.37])  # fmt: skip
    pose, speeds = _start(4)
    V, W = _commands(10, 4, seed=3)
    batch1 = MujocoBatch(**variants)
    batch2 = MujocoBatch(**variants, nthread=2)
    s1 = batch1.initial_state(pose, speeds)
    s2 = batch2.initial_state(pose, speeds)
    singles = []
    for b in range(4):
        p = MujocoBatch(**{k: v[b] for k, v in variants.items()})
        s = p.initial_state(pose[:, [b]], speeds[:, [b]])
        for n in range(10):
            s = p.step(s, V[n, [b]], W[n, [b]], n, Ts)
        singles.append(s)
    for n in range(10):
        s1 = batch1.step(s1, V[n], W[n], n, Ts)
        s2 = batch2.step(s2, V[n], W[n], n, Ts)
    np.testing.assert_array_equal(s1, np.concatenate(singles, axis=1))
    np.testing.assert_array_equal(s1, s2)
    # the variants are different robots: a lower floor friction changes the path
    assert np.abs(s1[:3, 0] - s1[:3, 1]).max() > 1e-3


def test_mjspec_model_is_the_xml_model_with_its_parameters():
    m = build_model(0.7, 15.0, 0.12, 0.40, kv=3.0, ki=40.0, torque_limit=4.0, armature=0.04,
                    timestep=0.004, cone="pyramidal")  # fmt: skip
    assert m.opt.timestep == 0.004 and m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    wheel = m.geom("front_left").id
    assert m.geom_size[wheel, 0] == 0.12 and m.geom_friction[wheel, 0] == 0.7
    assert m.body_pos[m.body("rear_right").id, 1] == -0.20
    np.testing.assert_allclose(m.body_mass[m.body("chassis").id], 15.0)
    assert np.all(m.actuator_gainprm[:4, 0] == 3.0) and np.all(m.actuator_gainprm[4:, 0] == 40.0)
    assert np.all(m.jnt_actfrcrange[1:] == (-4.0, 4.0)) and np.all(m.dof_armature[6:] == 0.04)


def test_a_bad_member_becomes_nan_and_leaves_the_others_alone(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the cwd
    plant = MujocoBatch()
    pose, speeds = _start(3)
    state = plant.initial_state(pose, speeds)
    bad = state.copy()
    bad[:, 1] = np.nan  # diverged before
    bad[7 + 1 + 11 + 6, 2] = 1e12  # a wheel spinning at 1e12 rad/s: MuJoCo's bad-qacc reset
    got = plant.step(bad, [0.2] * 3, [0.1] * 3, 0, Ts)
    assert np.isnan(got[:, 1]).all() and np.isnan(got[:, 2]).all()
    np.testing.assert_array_equal(got[:, 0], plant.step(state[:, [0]], [0.2], [0.1], 0, Ts)[:, 0])


@pytest.mark.parametrize("nthread", [1, 2])
def test_closed_loop_equals_the_stepping_loop_bit_for_bit(nthread):
    """Over 20 s of the Table 1 sinusoid (two gain sets) the batched path, which carries
    MuJoCo's solver warm start from each member's own rollout call, equals the stepping
    loop exactly: trajectories, MuJoCo states, warm starts and costs. The warm start is
    not idle: zeroing it every sample moves the stepping loop's own trajectory."""
    ref = sinusoid(Ts, duration=20.0)
    ctrl = LinearInterpolation.from_roots(np.array([[0.9, 0.9], [0.95, 0.93]]), Ts)
    pose, kw = (0.0, 0.0, np.pi / 4), dict(speeds0=(np.hypot(0.2, 0.2), 0.0))
    loop = simulate(ctrl, MujocoPioneer(stepping="loop"), ref, pose, **kw)
    batch = simulate(ctrl, MujocoPioneer(nthread=nthread), ref, pose, **kw)
    np.testing.assert_array_equal(batch.states[:, :7], loop.states[:, :7])
    # the loop's rows 7.. are (qpos, qvel, act, warm start); the batch's add the time first
    np.testing.assert_array_equal(batch.states[:, 8:], loop.states[:, 7:])
    np.testing.assert_array_equal(batch.cost, loop.cost)

    class ZeroWarm(MujocoPioneer):
        def step(self, state, V, W, n, Ts):
            state = state.copy()
            state[-10:] = 0.0  # the warm-start rows of the stepping loop's state
            return super().step(state, V, W, n, Ts)

    zero = simulate(ctrl, ZeroWarm(stepping="loop"), ref, pose, **kw)
    diff = np.abs(batch.states[:, :2] - loop.states[:, :2]).max()
    own = np.abs(zero.states[:, :2] - loop.states[:, :2]).max()
    assert own > 0 and diff <= 3.0 * own
    assert diff < 0.01


def test_the_vectorised_ramp_is_the_loops_repeated_steps_bit_for_bit():
    from linterp.plants.mujoco_rollout import _ramp

    rng = np.random.default_rng(7)
    start = np.concatenate([rng.uniform(-1, 1, 300), [0.25, -0.5, 0.0]])
    target = np.concatenate([rng.uniform(-1, 1, 300), [0.25, -0.5 + 1e-17, 0.1]])
    step, nsub = 0.3 * 0.002, 50
    got = _ramp(start, target, step, nsub)
    for b in range(start.size):
        s, t = float(start[b]), float(target[b])
        for k in range(nsub):
            s = t if abs(t - s) <= step else s + math.copysign(step, t - s)
            assert got[b, k] == s, (b, k)
