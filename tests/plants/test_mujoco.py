"""The MuJoCo Pioneer 3-AT plant: model, open-loop physics, calibration, interface, closed loop."""

import pickle

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
)

from linterp import LinearInterpolation, LinterpError, make_plant, simulate, sinusoid  # noqa: E402
from linterp.plants.mujoco import (  # noqa: E402
    DEFAULT_EFFECTIVE_TRACK,
    GEOMETRIC_TRACK,
    MujocoPioneer,
    calibrate_effective_track,
    measure_yaw_ratio,
)

Ts = 0.1


def _run_open_loop(plant, V, W, seconds, pose=None, speeds=None):
    B = np.size(V)
    pose = np.zeros((3, B)) if pose is None else pose
    s = plant.initial_state(pose, speeds)
    out = [s]
    for n in range(int(round(seconds / Ts))):
        s = plant.step(s, np.broadcast_to(V, (B,)), np.broadcast_to(W, (B,)), n, Ts)
        out.append(s)
    return np.stack(out)


def test_model_loads_steps_and_rests_on_the_floor():
    plant = make_plant("mujoco")
    assert plant.name == "mujoco"
    s = plant.initial_state(np.zeros((3, 1)))
    assert s.shape == (plant.n_state, 1)
    traj = _run_open_loop(plant, 0.0, 0.0, 1.0)
    # at rest with zero command it stays put (soft contact: sub-millimetre creep at most)
    assert np.all(np.isfinite(traj))
    assert np.abs(traj[-1, :3, 0]).max() < 1e-3


def test_forward_command_reaches_speed_within_5_percent():
    plant = MujocoPioneer()
    V = np.array([0.2, 0.5])
    traj = _run_open_loop(plant, V, 0.0, 4.0)
    # steady state: the ramp (0.3 m/s²) is over after < 2 s; mean speed over the last 1 s
    x = traj[:, 0]
    v_meas = (x[-1] - x[-11]) / 1.0
    assert np.all(np.abs(v_meas / V - 1.0) < 0.05)
    assert np.abs(traj[-1, 1]).max() < 1e-3  # a straight line: symmetric robot, no drift
    assert np.all(np.abs(traj[-1, 3] / V - 1.0) < 0.05)  # row 3 is the measured speed


def test_pure_turn_shows_skid_steer_and_calibration_fixes_it():
    rates = (0.25, 0.5, 1.0)
    geometric = measure_yaw_ratio(MujocoPioneer(effective_track=GEOMETRIC_TRACK), rates)
    # the tyres slide sideways: the robot turns markedly slower than the unicycle predicts
    assert np.all(geometric < 0.9)
    cal = calibrate_effective_track(rates=rates)
    assert cal.effective_track > GEOMETRIC_TRACK
    np.testing.assert_allclose(cal.ratio_geometric, geometric, rtol=1e-12)
    assert np.all(np.abs(np.array(cal.ratio_calibrated) - 1.0) < 0.05)
    # the plant's default is this calibration at the default parameters (2 % = the
    # spread of the ratio across the calibration rates)
    assert abs(DEFAULT_EFFECTIVE_TRACK / cal.effective_track - 1.0) < 0.02


def test_batch_equals_singles_and_state_is_authoritative():
    plant = MujocoPioneer()
    pose = np.array([[0.0, 1.0, -2.0], [0.0, 0.5, 3.0], [0.0, 1.0, -3.0]])
    speeds = np.array([[0.0, 0.2, 0.4], [0.0, 0.1, -0.3]])
    rng = np.random.default_rng(1)
    V = rng.uniform(-0.3, 0.6, size=(8, 3))
    W = rng.uniform(-1.0, 1.0, size=(8, 3))
    batch = plant.initial_state(pose, speeds)
    singles = [MujocoPioneer().initial_state(pose[:, [b]], speeds[:, [b]]) for b in range(3)]
    for n in range(8):
        batch = plant.step(batch, V[n], W[n], n, Ts)
        singles = [
            MujocoPioneer().step(s, V[n, [b]], W[n, [b]], n, Ts) for b, s in enumerate(singles)
        ]
    np.testing.assert_array_equal(batch, np.concatenate(singles, axis=1))
    # stepping the same state twice gives the same result: nothing hides in the MjData
    again = plant.step(batch, V[0], W[0], 0, Ts)
    np.testing.assert_array_equal(again, plant.step(batch, V[0], W[0], 0, Ts))


def test_heading_is_unwrapped_and_pickling_rebuilds_the_plant():
    plant = MujocoPioneer(friction=0.6)
    traj = _run_open_loop(plant, 0.0, 1.5, 6.0, speeds=(0.0, 1.5))
    assert traj[-1, 2, 0] > 2 * np.pi  # more than a full turn, never wrapped
    clone = pickle.loads(pickle.dumps(plant))
    assert clone == plant and clone.friction == 0.6
    s = plant.initial_state(np.zeros((3, 1)))
    np.testing.assert_array_equal(
        clone.step(s, [0.3], [0.2], 0, Ts), plant.step(s, [0.3], [0.2], 0, Ts)
    )


def test_bad_parameters_are_one_line_errors():
    with pytest.raises(LinterpError, match="plant.friction"):
        MujocoPioneer(friction=0.0)
    with pytest.raises(LinterpError, match="timestep"):
        MujocoPioneer(timestep=0.03)
    with pytest.raises(LinterpError, match="whole multiple"):
        MujocoPioneer(timestep=0.003).step(
            MujocoPioneer(timestep=0.003).initial_state(np.zeros((3, 1))), [0.0], [0.0], 0, Ts
        )


def test_tracks_the_table1_sinusoid_under_simulate():
    """Closed loop: the LI controller (p = 1) on 20 s of the Table 1 sinusoid.

    Bound: the robot starts on the reference and moving with it, the reference needs at
    most 0.28 m/s and 0.2 rad/s — far below every limit — so the only error is what the
    plant adds to the unicycle over one step: slip and the servo lag. A skid-steer error
    of a few % of the 0.03 m travelled per step gives mm, and the integrator removes the
    bias; 1 cm (a third of one step's travel) leaves room for the transient of the
    integrator, and a broken plant (wrong sign, wrong mapping, lost state) exceeds it by
    far.
    """
    ref = sinusoid(Ts, duration=20.0)
    roots = np.array([[0.9, 0.9], [0.95, 0.93]])
    ctrl = LinearInterpolation.from_roots(roots, Ts)
    plant = make_plant("mujoco")
    res = simulate(ctrl, plant, ref, (0.0, 0.0, np.pi / 4), speeds0=(np.hypot(0.2, 0.2), 0.0))
    assert not res.diverged.any()
    ex, ey = res.errors
    assert np.hypot(ex, ey).max() < 0.01
    # the engine freezing path: a state frozen by np.where stays a valid plant state
    frozen = np.where(np.array([True, False]), res.states[-1], res.states[-2])
    assert np.isfinite(plant.step(frozen, [0.1, 0.1], [0.0, 0.0], 0, Ts)).all()


def test_calibrate_cli(tmp_path):
    import json

    from typer.testing import CliRunner

    from linterp.cli import app

    runner = CliRunner()
    out = tmp_path / "cal.json"
    res = runner.invoke(app, ["calibrate", "--rates", "0.5", "--duration", "3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert abs(data["ratio_calibrated"][0] - 1.0) < 0.05
    assert f"plant.effective_track={data['effective_track']:.4f}" in res.output
    bad = runner.invoke(app, ["calibrate", "--rates", "-1", "--out", str(tmp_path / "x.json")])
    assert bad.exit_code == 2 and "--rates" in bad.output
    assert not (tmp_path / "x.json").exists()
    wrong = runner.invoke(app, ["calibrate", "--config", "configs/table1.toml"])
    assert wrong.exit_code == 2 and "plant.kind = 'mujoco'" in wrong.output


def test_make_plant_rejects_unknown_parameters():
    with pytest.raises(LinterpError, match="plant 'mujoco'"):
        make_plant("mujoco", fricton=0.5)


def test_the_mujoco_plant_runs_the_compiled_controller_step(monkeypatch):
    """Every workload's closed loop (native.loop.closed_loop, what Scenario.run calls) drives
    the MuJoCo plant with the compiled C controller step: the commands equal those of
    the numpy engine around CompiledController, and to round-off the numpy controller's."""
    from linterp import native
    from linterp.native import loop

    if not native.available():
        pytest.skip("compiled loop not built")
    ref = sinusoid(Ts, duration=5.0)
    ctrl = LinearInterpolation.from_roots(np.array([[0.9, 0.9]]), Ts)
    args = (make_plant("mujoco"), ref, (0.0, 0.0, np.pi / 4))
    kw = dict(speeds0=(np.hypot(0.2, 0.2), 0.0))
    calls = []
    real = loop.step
    monkeypatch.setattr(loop, "step", lambda *a, **k: calls.append(1) or real(*a, **k))
    got = loop.closed_loop(ctrl, *args, **kw)
    assert len(calls) == ref.n_steps  # one compiled step per sample
    want = simulate(loop.CompiledController(ctrl), *args, **kw)
    np.testing.assert_array_equal(got.V, want.V)
    plain = simulate(ctrl, *args, **kw)
    np.testing.assert_allclose(got.V, plain.V, rtol=1e-9, atol=1e-12)
