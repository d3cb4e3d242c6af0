"""Golden vectors: the closed-loop trace of linterp's Python controller on the table's scenario.

The exported C step is judged against these numbers. One row per control step n:

* the inputs of the step: the measured pose (x, y, theta), the reference at n and n + 1
  (x_ref, y_ref, x_ref_next, y_ref_next) and its derivatives at n (dx_ref, dy_ref,
  ddx_ref, ddy_ref; the baselines use them, the LI controller only at n = 0 for
  θ_ref,0 = "tangent");
* the controller's memory that step n starts from (``state_*``: θ_ref and the
  integrators U_j of (e_x, e_y, e_θ) for LI, θ_a for VFO, θ_r for Kanayama);
* the Python outputs V, W of that closed loop;
* V_f32, W_f32: the Python (double) outputs of the single step n when its inputs and its
  starting memory are first rounded to float32, which is what a float build holds.

Why the float build is judged one step at a time: a replay of recorded poses is open
loop, the robot does not answer the replayed commands, so nothing corrects the
integrators. A float rounding of 1e-7 in e_θ then accumulates in U_1, U_2 like a
constant disturbance of the double integrator, and after 600 steps W differs by 1e-2
rad/s (measured), although in closed loop the same float controller tracks within
micrometres of the double one. Starting every step from the recorded memory measures
the float arithmetic of the step itself; the closed-loop comparison is a separate test.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from linterp.errors import LinterpError

__all__ = ["Golden", "golden_trace", "replay", "INPUTS", "OUTPUTS", "state_columns"]

INPUTS = (
    "x", "y", "theta", "x_ref", "y_ref", "x_ref_next", "y_ref_next",
    "dx_ref", "dy_ref", "ddx_ref", "ddy_ref",
)  # fmt: skip
OUTPUTS = ("V", "W", "V_f32", "W_f32")


@dataclass(frozen=True)
class Golden:
    """The golden trace (n, :data:`INPUTS`, the state columns, :data:`OUTPUTS`)."""

    columns: dict  # name -> array of length n_steps, in file order
    cost: float  # C^Φ of this single run (the table's cost for the row, recomputed)
    n_steps: int

    def to_csv(self) -> str:
        """CSV text; floats as the shortest decimal that reads back to the same double."""
        names = list(self.columns)
        cols = [self.columns[c] for c in names]
        lines = [",".join(names)]
        for row in zip(*cols, strict=True):
            lines.append(",".join([str(int(row[0]))] + [repr(float(v)) for v in row[1:]]))
        return "\n".join(lines) + "\n"


def replay(controller, poses: np.ndarray, reference):
    """(V, W, memory) of ``controller`` (batch 1) fed the poses (3, N) open loop, step by
    step; memory[n] is the state that step n starts from."""
    N = poses.shape[1]
    V = np.empty(N)
    W = np.empty(N)
    memory = []
    state = controller.initial_state(poses[:, :1], reference)
    for n in range(N):
        memory.append(state)
        v, w, state = controller.step(state, poses[:, n : n + 1], reference, n)
        V[n], W[n] = float(np.asarray(v).ravel()[0]), float(np.asarray(w).ravel()[0])
    return V, W, memory


def state_columns(kind: str, p: int) -> list[str]:
    """Names of the memory columns: LI θ_ref then U_j of x, y, θ; VFO θ_a; Kanayama θ_r."""
    if kind == "vfo":
        return ["state_theta_a"]
    if kind in ("kanayama", "ramsete", "ltvlqr"):
        return ["state_theta_r"]
    if kind in ("stanley", "pursuit", "rpp"):
        return ["state_segment"]
    return ["state_theta_ref"] + [f"state_U{j + 1}_{c}" for j in range(p) for c in "xyt"]


def _flatten(state) -> list[float]:
    return [float(v) for field_ in state for v in np.asarray(field_).reshape(-1)]


def _unflatten(like, values: np.ndarray):
    out, i = [], 0
    for field_ in like:
        a = np.asarray(field_)
        out.append(values[i : i + a.size].reshape(a.shape))
        i += a.size
    return type(like)(*out)


def _f32(a):
    return np.asarray(a, dtype=np.float32).astype(float)


def one_step_f32(controller, poses, reference, memory):
    """(V, W) of every step n alone, from its memory and inputs rounded to float32."""
    # the whole reference: a path follower's step reads all of it, the others n and n + 1
    ref32 = _rounded(reference, reference.x.shape[0] - 1)
    p32 = _f32(poses)
    V = np.empty(poses.shape[1])
    W = np.empty(poses.shape[1])
    for n, state in enumerate(memory):
        s32 = _unflatten(state, _f32(_flatten(state)))
        v, w, _ = controller.step(s32, p32[:, n : n + 1], ref32, n)
        V[n], W[n] = float(np.asarray(v).ravel()[0]), float(np.asarray(w).ravel()[0])
    return V, W


def _rounded(reference, N: int):
    """The reference with every sample rounded to float32 (and back to double)."""

    def f32(a):
        return _f32(a[: N + 1])

    return replace(
        reference,
        x=f32(reference.x), y=f32(reference.y), dx=f32(reference.dx),
        dy=f32(reference.dy), ddx=f32(reference.ddx), ddy=f32(reference.ddy),
    )  # fmt: skip


def golden_trace(spec) -> Golden:
    """Simulate the exported controller on its table's scenario and record the trace.

    Raises LinterpError when that run diverges (its controls are then frozen at zero and
    no longer the controller's output) or when the replay of the recorded poses does not
    reproduce the recorded controls bit for bit (an engine/controller mismatch).
    """
    from linterp.core.engine import simulate
    from linterp.scenario import Scenario

    scenario = Scenario.from_config(spec.config)
    ctrl = spec.controller()
    # the numpy reference's run, so that its replay below is exact (the compiled loop
    # agrees with it to round-off; the exported C is judged against it with TOLERANCE)
    res = simulate(ctrl, scenario.run_plant(), scenario.reference, scenario.pose0,
                   scenario.n_steps, speeds0=scenario.speeds0, record=True,
                   window=scenario.window, divergence_distance=scenario.divergence_distance)  # fmt: skip
    if res.diverged[0]:
        raise LinterpError(
            f"sim {spec.sim} diverges at sample {int(res.diverged_at[0])} on its scenario; "
            "export a run that does not diverge"
        )
    N = res.n_steps
    ref = scenario.reference
    poses = res.states[:N, :3, 0].T  # (3, N)
    V, W, memory = replay(ctrl, poses, ref)
    if not (np.array_equal(V, res.V[:, 0]) and np.array_equal(W, res.W[:, 0])):
        raise LinterpError("replaying the recorded poses does not reproduce the recorded V, W")
    V32, W32 = one_step_f32(ctrl, poses, ref, memory)
    mem = np.array([_flatten(m) for m in memory])  # (N, state size)
    cols = {
        "n": np.arange(N),
        "x": poses[0], "y": poses[1], "theta": poses[2],
        "x_ref": ref.x[:N], "y_ref": ref.y[:N],
        "x_ref_next": ref.x[1 : N + 1], "y_ref_next": ref.y[1 : N + 1],
        "dx_ref": ref.dx[:N], "dy_ref": ref.dy[:N],
        "ddx_ref": ref.ddx[:N], "ddy_ref": ref.ddy[:N],
    }  # fmt: skip
    names = state_columns(spec.kind, spec.p)
    cols |= {name: mem[:, i] for i, name in enumerate(names)}
    cols |= {"V": V, "W": W, "V_f32": V32, "W_f32": W32}
    return Golden(columns=cols, cost=float(res.metrics()["cost"][0]), n_steps=N)
