"""The Table 1 report: numbers come from the Parquet files, figures are written."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import chromium, chromium_flags, small_config

from linterp.errors import LinterpError
from linterp.io.results import read_tune, write_tune
from linterp.report.table1 import claims, edge_note, fmt, make_report, table1_rows
from linterp.tuning import tune

N = 20
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    cfg = small_config()
    for p in (0, 1, 2):
        write_tune(tune(cfg, p, n=N, seed=1, jobs=1), d)
        write_tune(tune(cfg, p, n=N, seed=1, jobs=1, v_law="paper"), d)
    return d


@pytest.fixture(scope="module")
def report(results_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    path = make_report(results_dir, out, log=lambda s: None)
    return path, path.read_text()


def _row(text: str, p: int) -> list[str]:
    lines = [
        ln
        for ln in text.split("## Table 1")[1].split("\n## ")[0].splitlines()
        if ln.startswith(f"| {p} |")
    ]
    assert len(lines) == 1
    return [c.strip() for c in lines[0].strip("|").split("|")]


def test_table1_numbers_come_from_the_files(results_dir, report):
    _, text = report
    paper = {0: "0.0439", 1: "0.021", 2: "0.0058"}
    mins = {}
    for p in (0, 1, 2):
        df, _ = read_tune(results_dir / f"tune_li_lsq_p{p}.parquet")
        cost = df["cost"].to_numpy()
        b = int(np.argmin(cost))
        mins[p] = cost[b]
        row = _row(text, p)
        assert row[1] == fmt(cost[b])
        assert row[2].startswith(paper[p])
        assert row[4] == fmt(df["k"][b])
        for j in range(1, p + 1):
            assert row[4 + j] == fmt(df[f"K{j}"][b])
        assert fmt(float(np.median(cost))) in row
        assert f"{int((df['status'] == 'diverged').sum())}/{N}" in row
    assert _row(text, 1)[-1] == fmt(mins[0] / mins[1], 3)
    assert _row(text, 2)[-1] == fmt(mins[1] / mins[2], 3)


def test_claims_are_computed_not_asserted(results_dir, report):
    _, text = report
    frames = {p: read_tune(results_dir / f"tune_li_lsq_p{p}.parquet")[0] for p in (0, 1, 2)}
    c = claims(frames)
    m = [r["min"] for r in table1_rows(frames)]
    assert c[0]["holds"] == (m[0] > m[1] > m[2])
    below = int((frames[1]["cost"] < frames[0]["cost"].min()).sum())
    assert c[1]["ours"].startswith(f"{below}/{N} ")
    assert c[1]["holds"] == (below == N)
    assert f"{below}/{N} (" in text


def test_paper_law_section(results_dir, report):
    _, text = report
    section = text.split("## The literal `paper` velocity law")[1]
    for p in (0, 1, 2):
        df, _ = read_tune(results_dir / f"tune_li_paper_p{p}.parquet")
        div = int((df["status"] == "diverged").sum())
        over = int((df["cost"] > 1).sum())
        assert f"| {p} | {N} | {div} | {over} |" in section


def test_figures_written(report):
    path, text = report
    for name in ("fig2.png", "fig2_paper_law.png"):
        f = path.parent / name
        assert f.stat().st_size > 10_000 and f.read_bytes()[:8] == PNG
        assert f"]({name})" in text


def test_missing_paper_law_files_are_named_and_nothing_is_run(tmp_path):
    """The report only reads: a missing paper-law table is named, nothing is computed,
    and no output directory is created."""
    res = tmp_path / "res"
    cfg = small_config()
    write_tune(tune(cfg, 1, n=6, seed=2, jobs=1), res)
    with pytest.raises(LinterpError, match="lacks tune_li_paper_p1.parquet") as err:
        make_report(res, tmp_path / "rep", log=lambda s: None)
    assert err.value.param == "results"
    assert sorted(p.name for p in res.iterdir()) == ["tune_li_lsq_p1.parquet"]
    assert not (tmp_path / "rep").exists()
    path = make_report(res, tmp_path / "rep", paper_law=False, log=lambda s: None)
    assert "Not included" in path.read_text()


def test_no_results_is_an_error(tmp_path):
    with pytest.raises(LinterpError, match="no tune_li_lsq_p"):
        make_report(tmp_path, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_fig2_diverged_runs_have_no_height_on_the_cost_axis(tmp_path):
    """Diverged runs (C^Φ = ∞) are ticks in a labelled strip of their own, never marks at
    a made-up height of the cost axis."""
    from linterp.report import plots

    rng = np.random.default_rng(0)
    cost = 10 ** rng.uniform(-4, 0, 50)
    cost[::7] = np.inf  # diverged runs cost +inf
    fig = plots.fig2_figure({0: cost, 1: np.full(5, np.inf)}, "test")
    a = fig.axes[0]
    finite = [ln for ln in a.get_lines() if ln.get_label().startswith("finite")][0]
    np.testing.assert_array_equal(finite.get_ydata(), cost[np.isfinite(cost)])
    # no line of the cost axis sits at an x of a diverged run
    diverged = set(np.flatnonzero(~np.isfinite(cost)))
    for ln in a.get_lines():
        assert not diverged & set(np.asarray(ln.get_xdata(), dtype=float).astype(int).tolist())
    strip = a.child_axes[0]
    assert "diverged" in strip.get_ylabel()
    ticks = np.concatenate([c.get_positions() for c in strip.collections])
    np.testing.assert_array_equal(np.sort(ticks), sorted(diverged))
    assert "8 diverged" in a.get_title() or "the 8 diverged" in a.get_title()
    plots.pyplot().close(fig)


def test_fig2d_uses_markers_and_marks_the_paper_as_another_plant():
    from linterp.report import plots

    costs = {p: np.array([1e-3 / 3**p, 1.0]) for p in (0, 1, 2)}
    fig = plots.fig2_figure(costs, "test")
    d = fig.axes[3]
    assert not d.patches  # no bars: a bar's length means nothing on a log axis
    ours, paper = d.get_lines()[:2]
    np.testing.assert_allclose(ours.get_ydata(), [1e-3, 1e-3 / 3, 1e-3 / 9])
    np.testing.assert_allclose(paper.get_ydata(), [plots.PAPER_MINIMA[p] for p in (0, 1, 2)])
    assert ours.get_marker() != paper.get_marker()
    assert "another plant" in paper.get_label()
    plots.pyplot().close(fig)


def test_cost_against_roots_figure(report, results_dir):
    path, text = report
    assert (path.parent / "cost_vs_roots.png").read_bytes()[:8] == PNG
    assert "](cost_vs_roots.png)" in text


def test_run_figure_stops_at_divergence_and_has_an_error_panel():
    from linterp import LinearInterpolation, Scenario, load_config
    from linterp.report.plots import pyplot, run_figure

    over = ["simulation.n_steps=200", "initial.pose=[0.0, 0.3, 0.785]"]  # off the reference
    over.append("simulation.divergence_distance=0.5")
    scen = Scenario.from_config(load_config("configs/table1.toml", over))
    ctrl = LinearInterpolation(k=np.array([1.3]), K=np.zeros((1, 0)), Ts=scen.Ts)  # unstable
    res = scen.run(ctrl)
    k = int(res.diverged_at[0])
    assert 0 < k < 200
    fig = run_figure(res)
    a, b = fig.axes[0], fig.axes[1]
    robot = [ln for ln in a.get_lines() if ln.get_label() == "robot"][0]
    assert len(robot.get_xdata()) == k + 1
    assert a.child_axes  # the zoomed inset
    err = [ln for ln in b.get_lines() if ln.get_label() == "|e|"][0]
    assert b.get_yscale() == "log" and len(err.get_xdata()) == k + 1
    assert a.get_legend() is not None
    pyplot().close(fig)


@pytest.mark.parametrize("fmt_", ["png", "svg", "pdf"])
def test_figures_in_every_format_and_deterministic(tmp_path, fmt_):
    from linterp.report import plots

    costs = {0: np.array([1e-3, 2e-3, np.inf])}
    a = plots.fig2(costs, tmp_path / f"a.{fmt_}", "test")
    b = plots.fig2(costs, tmp_path / f"b.{fmt_}", "test")
    magic = {"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF"}[fmt_]
    assert a.read_bytes().startswith(magic)
    assert a.read_bytes() == b.read_bytes()  # no creation date in the file
    with pytest.raises(LinterpError, match="must end in .png, .svg or .pdf"):
        plots.fig2(costs, tmp_path / "c.jpg", "test")


def test_bad_input_file_creates_no_output_directory(tmp_path, results_dir):
    import shutil

    res = tmp_path / "res"
    shutil.copytree(results_dir, res)
    (res / "tune_li_paper_p1.parquet").write_bytes(b"not parquet")
    with pytest.raises(LinterpError, match="tune_li_paper_p1.parquet' is not a readable Parquet"):
        make_report(res, tmp_path / "out", log=lambda s: None)
    assert not (tmp_path / "out").exists()


def test_edge_note_only_when_every_best_run_sits_at_the_lower_edge():
    a, b = 0.88, 0.99  # 10 % of the width: roots up to 0.891
    at_edge = [{"p": 0, "roots": [0.8802]}, {"p": 1, "roots": [0.8800, 0.8838]}]
    assert "edge a = 0.88" in edge_note(at_edge, a, b)
    inside = [*at_edge, {"p": 2, "roots": [0.8903, 0.9891, 0.9886]}]
    assert edge_note(inside, a, b) is None


def test_single_p_report_says_what_the_claims_need(tmp_path):
    res = tmp_path / "res"
    write_tune(tune(small_config(), 1, n=6, seed=2, jobs=1), res)
    text = make_report(res, tmp_path / "rep", paper_law=False, log=lambda s: None).read_text()
    section = text.split("## The paper's claims, checked")[1].split("\n## ")[0]
    assert "need p = 0 and p = 1" in section and "| claim |" not in section


def test_report_html_is_self_contained(report):
    path, text = report
    page = (path.parent / "report.html").read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) == text.count("![") and all(
        s.startswith("data:image/png;base64,") for s in imgs
    )
    assert not re.search(r'(src|href)="(https?:)?//', page)  # nothing fetched from a network
    assert page.count("<table>") == text.count("\n|---")
    assert "<script>" in page and "aria-sort" in page


def test_report_html_in_headless_chromium(report, results_dir, tmp_path):
    """The page renders offline in a real browser, shows the Table 1 values, and its
    tables sort on a click (Debian's chromium package; skipped where it is absent)."""
    import subprocess

    browser = chromium()
    if browser is None:
        pytest.skip("no Chromium installed (apt-get install chromium)")
    path, text = report
    page = (path.parent / "report.html").read_text()
    # click the "min C^Φ (ours)" header of Table 1 and record the row order
    probe = (
        "<script>var t = document.querySelector('table'); t.rows[0].cells[1].click();"
        "document.body.setAttribute('data-order', Array.from(t.tBodies[0].rows)"
        ".map(function (r) { return r.cells[0].textContent; }).join(','));</script></body>"
    )
    test_page = tmp_path / "probe.html"
    test_page.write_text(page.replace("</body>", probe))
    flags = chromium_flags(tmp_path)
    shot = tmp_path / "shot.png"
    url = (path.parent / "report.html").resolve().as_uri()
    subprocess.run([browser, *flags, f"--screenshot={shot}", "--window-size=1200,2000", url],
                   capture_output=True, timeout=120, check=False)  # fmt: skip
    assert shot.read_bytes()[:8] == PNG and shot.stat().st_size > 20_000
    dom = subprocess.run([browser, *flags, "--dump-dom", test_page.resolve().as_uri()],
                         capture_output=True, text=True, timeout=120, check=True).stdout  # fmt: skip
    # the Table 1 minima, as read from the Parquet files, are on the rendered page
    ours = {
        p: read_tune(results_dir / f"tune_li_lsq_p{p}.parquet")[0]["cost"].min() for p in (0, 1, 2)
    }
    for m in ours.values():
        assert f"<td>{fmt(m)}</td>" in dom
    assert "C<sup>Φ</sup>" in dom and "s<sup>−j</sup>" in dom  # exponents, not caret text
    # and a click on the header sorts the rows by that column (ascending)
    expected = ",".join(str(p) for p in sorted(ours, key=ours.get))
    assert f'data-order="{expected}"' in dom
