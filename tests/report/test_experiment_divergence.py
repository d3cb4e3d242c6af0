"""A diverged run's curves in an experiment figure stop at its divergence, marked ×."""

from __future__ import annotations

import numpy as np
from helpers import ROOT

from linterp.experiments import resolve_specs, run_experiment
from linterp.io.names import experiment_run
from linterp.io.results import read_frame
from linterp.report.experiments import experiment_figure
from linterp.scenario.config import load_config
from linterp.scenario.sec5 import experiment_scenario

# half a lap of each circle (78.5 s): C3's fallback gains (the Table 1 best) diverge on
# the first circle, C1's follow it to the end
HALF_LAPS = ["experiments.circles.laps=0.5"]


def _lines(ax, color):
    return [ln for ln in ax.get_lines() if ln.get_color() == color]


def test_a_diverged_runs_curves_stop_at_its_divergence(tmp_path):
    cfg = load_config(ROOT / "configs" / "experiments.toml", HALF_LAPS)
    specs = resolve_specs(cfg, ["C1", "C3"], "/nonexistent-results-dir")
    run_experiment(experiment_scenario("circles", cfg), specs, tmp_path)
    c1, m1 = read_frame(tmp_path / experiment_run("circles", "C1"))
    c3, m3 = read_frame(tmp_path / experiment_run("circles", "C3"))
    assert m1["status"] != "diverged" and m3["status"] == "diverged"
    k = int(m3["diverged_at"])
    assert 0 < k < len(c3) - 100  # the frozen robot after k is in the file
    fig = experiment_figure(tmp_path, "circles", ["C1", "C3"])
    a, b, c, d, e, f = fig.axes[:6]
    col1 = next(ln.get_color() for ln in a.get_lines() if ln.get_label().startswith("C1"))
    col3 = next(ln.get_color() for ln in a.get_lines() if ln.get_label().startswith("C3"))
    assert "diverged at t = " in next(ln.get_label() for ln in a.get_lines()
                                      if ln.get_label().startswith("C3"))  # fmt: skip
    for axis in (a, b, c, d):
        curve, mark = _lines(axis, col3)[:2]
        assert len(curve.get_xdata()) == k + 1  # up to the divergence sample, not after
        assert mark.get_marker() == "X"
        assert len(_lines(axis, col1)[0].get_xdata()) == len(c1)
    np.testing.assert_array_equal(_lines(a, col3)[0].get_xdata(), c3["x"].iloc[: k + 1])
    np.testing.assert_array_equal(_lines(b, col3)[1].get_xdata(), [c3["t"].iloc[k]])
    for axis in (e, f):  # the commands applied before the divergence
        (curve,) = _lines(axis, col3)
        assert len(curve.get_xdata()) == k and curve.get_xdata()[-1] < c3["t"].iloc[k]
