"""Plants: advance a batch of robot states over one sampling period under a zero-order hold.

States are stored components-first, shape (n_state, batch); the first three rows are
always the pose (x, y, θ) with θ unwrapped (never taken modulo 2π), so controllers can
difference headings. Every plant has

* ``initial_state(pose, speeds=None)`` — pose (3, batch) and optionally the initial
  (V, W) of a plant with velocity states, (2,) or (2, batch) → state (n_state, batch);
  ``speeds=None`` starts at rest. Purely kinematic plants ignore ``speeds``;
* ``step(state, V, W, n, Ts)`` — the state at t_{n+1} after holding (V, W) for Ts.

:data:`PLANTS` lists the plant kinds, once; the ``mujoco`` plant is imported only when
asked for, since it needs the optional ``mujoco`` package.
"""

from __future__ import annotations

from .._choices import PLANTS
from ..errors import LinterpError
from .disturbance import ActuatorDisturbance
from .kinematic import Kinematic, UncertainKinematic, arc_step
from .mobilesim import MobileSim
from .pioneer import PIONEER_PARAMETERS, Pioneer

__all__ = [
    "Kinematic",
    "UncertainKinematic",
    "Pioneer",
    "MobileSim",
    "ActuatorDisturbance",
    "PIONEER_PARAMETERS",
    "PLANTS",
    "arc_step",
    "make_plant",
]

# PLANTS (linterp._choices): every kind a config may name; "mujoco" is built lazily
_CLASSES = {"kinematic": Kinematic, "pioneer": Pioneer, "mobilesim": MobileSim}


def make_plant(kind: str, **params):
    """Build a plant by name: kinematic, pioneer, mobilesim (and mujoco when installed)."""
    if kind == "kinematic" and "uncertainty" in params:
        return UncertainKinematic(params.pop("uncertainty"), **params)
    if kind == "mujoco":
        try:
            from .mujoco import MujocoPioneer
        except ImportError as exc:
            raise LinterpError(
                "plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
            ) from exc
        try:
            return MujocoPioneer(**params)
        except TypeError as exc:
            raise LinterpError(f"plant 'mujoco': {exc}") from None
    try:
        cls = _CLASSES[kind]
    except KeyError:
        raise LinterpError(
            f"plant kind must be one of {', '.join(PLANTS)}; got {kind!r}", param="kind"
        ) from None
    try:
        return cls(**params)
    except TypeError as exc:
        raise LinterpError(f"plant {kind!r}: {exc}") from None
