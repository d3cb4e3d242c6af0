"""Geometric path metrics (linterp.core.pathmetrics) on runs whose values are known."""

from __future__ import annotations

import numpy as np
import pytest

import linterp as L
from linterp.core.pathmetrics import path_metrics
from linterp.errors import LinterpError

TS = 0.1


def test_parallel_trailing_run():
    """A robot 0.1 m to the right of a line, 0.2 m behind its reference, heading along
    it: cross-track 0.1, heading 0, lag 0.2, never at the end; on the reference itself
    every error is 0 and it completes when it is within 5 cm of the end."""
    v, h = 0.3, 0.5
    ref = L.make_reference("line", TS, duration=10.0, speed=v, heading=h)
    c, s = np.cos(h), np.sin(h)
    back = np.maximum(np.hypot(ref.x - ref.x[0], ref.y - ref.y[0]) - 0.2, 0.0)
    off = np.stack([ref.x[0] + back * c + 0.1 * s, ref.y[0] + back * s - 0.1 * c,
                    np.full(ref.x.size, h)], axis=1)  # fmt: skip
    on = np.stack([ref.x, ref.y, np.full(ref.x.size, h)], axis=1)
    m = path_metrics(np.stack([off, on], axis=2), ref)
    np.testing.assert_allclose(m["cross_track_rms"], [0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(m["heading_rms"], [0.0, 0.0], atol=1e-12)
    late = np.arange(ref.x.size) * v * TS >= 0.2
    assert m["lag_max"][0] == pytest.approx(0.2, abs=1e-12)
    assert m["lag_mean"][0] == pytest.approx(
        np.where(late, 0.2, np.arange(ref.x.size) * v * TS).mean(), abs=1e-9
    )
    assert m["time_to_complete"][0] == np.inf
    N = ref.n_steps
    first = int(np.ceil(N - 0.05 / (v * TS) - 1e-9))
    assert m["time_to_complete"][1] == pytest.approx(first * TS)


def test_per_member_references_are_refused():
    ref = L.make_reference("line", TS, duration=1.0, speed=0.3)
    two = L.Reference(TS, *(np.stack([getattr(ref, f)] * 2, axis=1)
                            for f in ("x", "y", "dx", "dy", "ddx", "ddy")))  # fmt: skip
    with pytest.raises(LinterpError, match="shared by the batch"):
        path_metrics(np.zeros((ref.x.size, 3, 2)), two)
