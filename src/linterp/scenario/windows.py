"""Named cost windows: where eq. (25) is summed, recorded by name in every table.

* ``reach`` — from the first sample where the position error is at most the reach
  distance, to the end (the paper's "when the robot reaches the desired trajectory");
* ``whole`` — the whole run, from t = 0;
* ``late:t1:t2`` — the fixed window t ∈ [t1, t2] s, whatever the robot did before
  (after the approach, so that a persistent error, not the approach, is counted);
* ``common`` — per scenario, from the sample where the last controller of a
  comparison reached (:func:`common_start`): every controller is judged on the same
  samples. It needs the comparison's reach samples, so it is computed by a second run.

The robust evaluation always computes the ``reach`` and ``whole`` costs; a ``late`` or
``common`` window adds the column ``cost_window`` (the ``window`` cost).
docs/robust-tuning.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.cost import CostWindow
from ..errors import LinterpError

__all__ = ["NamedWindow", "parse_window", "common_start"]


@dataclass(frozen=True)
class NamedWindow:
    """One named window (module docstring); ``t1``, ``t2`` only for ``late``."""

    kind: str
    t1: float = 0.0
    t2: float | None = None

    @property
    def label(self) -> str:
        if self.kind == "late":
            return f"late:{self.t1:g}:{self.t2:g}"
        return self.kind

    def cost_window(self, reach_distance: float, start_n=None) -> CostWindow:
        """The engine's window: ``start_n`` (per member) for ``common``."""
        if self.kind == "reach":
            return CostWindow(0.0, reach_distance)
        if self.kind == "whole":
            return CostWindow()
        if self.kind == "late":
            return CostWindow(self.t1, None, self.t2)
        if start_n is None:
            raise LinterpError(
                "the common window needs the comparison's reach samples", param="window"
            )
        return CostWindow(0.0, None, None, np.asarray(start_n, dtype=np.int64))


def parse_window(text: str) -> NamedWindow:
    """``reach``, ``whole``, ``common`` or ``late:t1:t2`` (0 <= t1 < t2, seconds)."""
    t = str(text).strip().lower()
    if t in ("reach", "whole", "common"):
        return NamedWindow(t)
    parts = t.split(":")
    if len(parts) == 3 and parts[0] == "late":
        try:
            t1, t2 = float(parts[1]), float(parts[2])
        except ValueError:
            t1 = t2 = math.nan
        if math.isfinite(t1) and math.isfinite(t2) and 0 <= t1 < t2:
            return NamedWindow("late", t1, t2)
    raise LinterpError(
        f"window must be reach, whole, common or late:t1:t2 with 0 <= t1 < t2 s; got {text!r}",
        param="window",
    )


def common_start(reached_at: np.ndarray) -> np.ndarray:
    """Per scenario, the sample where the last of the compared controllers reached:
    ``reached_at`` is (controllers, S), −1 for never; a scenario some controller never
    reached gets a start past the run (its common window never opens: cost +inf)."""
    r = np.asarray(reached_at, dtype=np.int64)
    never = (r < 0).any(axis=0)
    return np.where(never, np.iinfo(np.int32).max, r.max(axis=0))
