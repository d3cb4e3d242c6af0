"""Figures that do not hide failures and can be read: reversing marked, the zoom inset
only where it helps, symlog command axes with readable ticks, gains in significant
digits, the reference start in the legend, and every validation run in its ECDF."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from linterp.api import simulate
from linterp.core.plotting import run_figure
from linterp.experiments.runner import ControllerSpec
from linterp.report.experiments import symlog_ticks
from linterp.report.robust import ecdf_steps

ROOTS = "0.880913,0.889472,0.883568"
CONFIG = ROOT / "configs" / "table1.toml"
EXPERIMENT_SHORT = ["experiments.square.side=0.5"]  # a short square: a quick run


def _run(*sets):
    return simulate(p=2, roots=ROOTS, config=CONFIG, sets=list(sets)).result


def test_reversing_is_marked_and_counted():
    res = _run("initial.pose=[0.5,0.0,3.14]", "initial.speeds=[0,0]")
    n_back = int((res.V[:, 0] < 0).sum())
    assert n_back > 0  # this start drives the robot backwards
    fig = run_figure(res)
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert f"reversing (V < 0): {n_back} of {res.n_steps} samples" in labels
    fig = run_figure(_run())  # the Table 1 run never reverses: no such entry
    assert not any("reversing" in ln.get_label() for ln in fig.axes[0].get_lines())


def test_inset_is_a_true_zoom_even_off_the_reference():
    """The inset spans at most 15 % of the path's smaller extent (before: 3 |e| of the
    largest error, 30 m wide for a run that left at 10 m, larger than its axes)."""
    for sets in ((), ("initial.pose=[-1.0,0.5,0.0]", "initial.speeds=[0,0]")):
        res = _run(*sets)
        fig = run_figure(res)
        a = fig.axes[0]
        (box,) = a.child_axes
        k = int(res.diverged_at[0])
        end = k + 1 if k >= 0 else res.n_steps + 1
        xs = np.concatenate([res.states[:end, 0, 0], res.x_ref[:end]])
        ys = np.concatenate([res.states[:end, 1, 0], res.y_ref[:end]])
        extent = min(np.ptp(xs), np.ptp(ys))
        assert np.ptp(box.get_xlim()) <= 0.15 * extent + 1e-12
        assert np.ptp(box.get_ylim()) <= 0.15 * extent + 1e-12
        assert "robot start" in [ln.get_label() for ln in a.get_lines()]


@pytest.mark.parametrize("top", [1.2, 3.0, 9.9, 10.0, 250.0, 4e3])
def test_symlog_ticks_do_not_crowd_zero(top):
    t = np.array(symlog_ticks(top, 0.5))
    assert (t == -t[::-1]).all() and 0.0 in t and 0.5 in t  # symmetric, 0 and the edge
    assert not ((np.abs(t) > 0) & (np.abs(t) < 0.5)).any()  # nothing between 0 and ±0.5
    big = t[t > 0.5]
    assert big.size >= 1 and big.max() <= max(top, 1.0)
    if big.size > 1:  # one per decade, never 1 and 0.5 (0.3 decades apart) together
        assert np.allclose(np.diff(np.log10(big)), 1) and 1.0 not in big


def test_legend_gains_in_significant_digits():
    spec = ControllerSpec("C3", "li", {"k": 0.692317, "K": [0.36832, 0.000626]}, "test")
    assert "K2=0.000626" in spec.describe() and "k=0.692" in spec.describe()


def test_ecdf_counts_every_run_and_shows_an_infinite_median():
    x, y = ecdf_steps(np.array([1.0, np.inf, 2.0, np.inf, np.inf]), 100.0)
    np.testing.assert_array_equal(x, [1, 1, 2, 100, 100, 100])
    np.testing.assert_allclose(y, [0, 0.2, 0.4, 0.6, 0.8, 1.0])
    # more than half infinite: the curve is below 0.5 at every finite cost
    assert y[x < 100].max() < 0.5


def test_experiment_figure_names_the_reference_start_and_reads_commands(tmp_path):
    from linterp.experiments import resolve_specs, run_experiment
    from linterp.report.experiments import experiment_figure
    from linterp.scenario.config import load_config
    from linterp.scenario.sec5 import experiment_scenario

    cfg = load_config(ROOT / "configs" / "experiments.toml", EXPERIMENT_SHORT)
    specs = resolve_specs(cfg, ["C1", "C3"], "/nonexistent-results-dir")
    run_experiment(experiment_scenario("square", cfg), specs, tmp_path)
    fig = experiment_figure(tmp_path, "square", ["C1", "C3"])
    assert "reference start (t = 0)" in [ln.get_label() for ln in fig.axes[0].get_lines()]
    for axis in fig.axes[4:6]:
        if axis.get_yscale() == "symlog":
            t = np.asarray(axis.get_yticks())
            assert not ((np.abs(t) > 0) & (np.abs(t) < 0.5)).any()
        else:  # within ±1: linear, with matplotlib's ticks
            assert np.abs(axis.dataLim.intervaly).max() <= 1.0 and len(axis.get_yticks()) >= 3


def _history(seeds: int):
    import pandas as pd

    rows = []
    for seed in range(seeds):
        best = np.minimum.accumulate(np.array([5.0, 3.0, 4.0, 1.0, 2.0]) * (1 + seed))
        rows += [{"method": "random", "seed": seed, "n_sims": i + 1, "best_so_far": b,
                  "case": "table1", "controller": "li", "p": 1, "objective": ""}
                 for i, b in enumerate(best)]  # fmt: skip
    return pd.DataFrame(rows)


@pytest.mark.parametrize("seeds", [1, 3])
def test_convergence_draws_steps_and_names_the_cost(tmp_path, seeds, monkeypatch):
    from linterp.report import convergence

    figures = []
    monkeypatch.setattr(convergence, "save_figure", lambda fig, path: figures.append(fig))
    convergence.plot_convergence(_history(seeds), tmp_path / "c.png", "t")
    ax = figures[0].axes[0]
    (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("random")]
    assert line.get_drawstyle() == "steps-post"  # best-so-far holds until a better one
    want = "random (1 seed)" if seeds == 1 else f"random (median of {seeds} seeds)"
    assert line.get_label() == want and "median of 1" not in line.get_label()
    assert "C^{\\Phi}" in ax.get_ylabel()


def test_fig2_panels_share_one_scale_and_roots_figure_says_roots(tmp_path, monkeypatch):
    import pandas as pd

    from linterp.report import plots

    narrow = np.linspace(1.0, 3.0, 20)  # within a decade: alone it would be linear
    wide = np.geomspace(1e-3, 1.0, 20)
    fig = plots.fig2_figure({0: narrow, 1: wide}, "s")
    assert [ax.get_yscale() for ax in fig.axes[:2]] == ["log", "log"]
    fig = plots.fig2_figure({0: narrow, 1: narrow * 2}, "s")
    assert [ax.get_yscale() for ax in fig.axes[:2]] == ["linear", "linear"]
    figures = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: figures.append(fig))
    frame = pd.DataFrame({"k": np.linspace(0.88, 0.99, 20), "r1": np.linspace(0.88, 0.99, 20),
                          "cost": wide})  # fmt: skip
    plots.cost_vs_roots({0: frame}, tmp_path / "r.png", "s", 0.88)
    title = figures[0]._suptitle.get_text()
    assert "against the roots" in title and "the gains" not in title
