"""The benchmark leaderboard on small matrices made by hand (tests/board_matrix.py):
the statistics against numpy, scipy and hand computations, families aggregated into
``all``, failures counted by kind, the paired tests with Holm's correction per scope,
the files written all at once or not at all, and the page in headless Chromium."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
from board_matrix import IDS, LABELS, hand_matrix, make_matrix, make_tuning, synthetic_matrix
from helpers import chromium, chromium_flags
from scipy.stats import binomtest, wilcoxon

from linterp.errors import LinterpError
from linterp.report import leaderboard as lb
from linterp.report.board_figures import pareto_front, winloss_grid
from linterp.report.board_stats import add_win_counts, leaderboard_table, pairwise_table
from linterp.report.markdown import table_problems
from linterp.report.table1 import fmt
from linterp.tuning.paired import holm

PNG = b"\x89PNG\r\n\x1a\n"


def _row(board, ctrl, family="all"):
    sel = board[(board["controller"] == ctrl) & (board["family"] == family)]
    assert len(sel) == 1
    return sel.iloc[0]


def _costs(matrix, ctrl, family="all"):
    sel = matrix[matrix["controller"] == ctrl].sort_values("scenario")
    if family != "all":
        sel = sel[sel["family"] == family]
    return sel["cost"].to_numpy(dtype=float)


def test_cost_statistics_equal_numpy_and_a_hand_cvar():
    matrix, tuning = hand_matrix()
    board = leaderboard_table(matrix, tuning)
    for ctrl in ("li-p1", "vfo", "kanayama"):
        for fam in ("line", "turn", "all"):
            c, r = _costs(matrix, ctrl, fam), _row(board, ctrl, fam)
            assert r["n"] == c.size
            assert r["median"] == np.quantile(c, 0.5, method="higher")
            assert r["p95"] == np.quantile(c, 0.95, method="higher")
            # CVaR_0.9 of S samples: the worst m = 0.1·S, the last one fractionally
            s, m = np.sort(c)[::-1], 0.1 * c.size
            full = int(np.floor(m + 1e-12))
            hand = (s[:full].sum() + (m - full) * s[full]) / m
            assert r["cvar90"] == pytest.approx(hand, rel=1e-12)
    # 16 scenarios: m = 1.6, the worst cost and 0.6 of the next
    c = np.sort(_costs(matrix, "li-p1"))[::-1]
    assert _row(board, "li-p1")["cvar90"] == pytest.approx((c[0] + 0.6 * c[1]) / 1.6)
    # two failures in 16 (12.5 %) put the P95 and the CVaR_0.9 at ∞, not the median
    k = _row(board, "kanayama")
    assert np.isinf(k["p95"]) and np.isinf(k["cvar90"]) and np.isfinite(k["median"])


def test_failures_are_counted_by_kind_with_exact_bounds():
    matrix, tuning = hand_matrix()
    board = leaderboard_table(matrix, tuning, confidence=0.9)
    k = _row(board, "kanayama")
    assert (k["failures"], k["diverged"], k["never_reached"]) == (2, 1, 1)
    assert k["failure_rate"] == 2 / 16
    ci = binomtest(2, 16).proportion_ci(0.9, method="exact")
    assert (k["failure_low"], k["failure_high"]) == pytest.approx((ci.low, ci.high), abs=1e-12)
    upper = binomtest(2, 16, alternative="less").proportion_ci(0.9, method="exact").high
    assert k["failure_upper"] == pytest.approx(upper, abs=1e-12)
    line, turn = _row(board, "kanayama", "line"), _row(board, "kanayama", "turn")
    assert (line["diverged"], line["never_reached"]) == (1, 0)
    assert (turn["diverged"], turn["never_reached"]) == (0, 1)
    none = _row(board, "li-p1")
    assert none["failures"] == 0 and none["failure_upper"] == pytest.approx(1 - 0.1 ** (1 / 16))


def test_a_failed_status_with_a_finite_cost_is_a_failure():
    fams = ["a"] * 4
    status = {"x": ["ok", "never_reached", "ok", "ok"]}
    m = make_matrix({"x": [0.1, 0.2, 0.3, 0.4], "y": [0.1, 0.2, 0.3, 0.4]}, fams, status=status)
    board = leaderboard_table(m, make_tuning(["x", "y"]))
    x = _row(board, "x")
    assert x["failures"] == 1 and x["never_reached"] == 1
    assert x["median"] == 0.4 and np.isinf(x["p95"])  # 0.1, 0.3, 0.4, ∞
    pair = pairwise_table(m, min_pairs=99)
    assert (pair.iloc[0]["a"], pair.iloc[0]["b"]) == ("y", "x")  # ranked: y above x
    assert pair.iloc[0]["n_nonzero"] == 1 and pair.iloc[0]["a_better"] == 1


def test_families_aggregate_into_all():
    matrix, tuning = hand_matrix()
    board = leaderboard_table(matrix, tuning)
    for ctrl in ("li-p1", "vfo", "kanayama"):
        fams = board[(board["controller"] == ctrl) & (board["family"] != "all")]
        top = _row(board, ctrl)
        for col in ("n", "failures", "diverged", "never_reached"):
            assert top[col] == fams[col].sum()
        share = matrix[matrix["controller"] == ctrl]["reversing_share"].mean()
        assert top["reversing_share"] == pytest.approx(share, rel=1e-12)
    assert list(dict.fromkeys(board["family"])) == ["line", "turn", "all"]
    # the rank within each scope follows the median: li-p1, vfo, kanayama
    for fam in ("line", "turn", "all"):
        part = board[board["family"] == fam]
        assert part["controller"].tolist() == ["li-p1", "vfo", "kanayama"]
        assert part["rank"].tolist() == [1, 2, 3]


def test_time_to_reach_and_effort_follow_their_definitions():
    matrix, tuning = hand_matrix()
    board = leaderboard_table(matrix, tuning)
    one = matrix[matrix["controller"] == "kanayama"]
    ttr = one["time_to_reach"].to_numpy()
    want = np.quantile(np.where(np.isfinite(ttr), ttr, np.inf), 0.5, method="higher")
    assert _row(board, "kanayama")["time_to_reach"] == want
    ok = one[np.isfinite(one["cost"])]["effort"].to_numpy()
    assert _row(board, "kanayama")["effort"] == np.median(ok[np.isfinite(ok)])


def test_tuning_facts_are_joined_per_controller():
    matrix, tuning = hand_matrix()
    board = leaderboard_table(matrix, tuning[tuning["controller"] != "vfo"])
    li = _row(board, "li-p1", "line")
    src = tuning.set_index("controller").loc["li-p1"]
    for col in ("gains", "objective", "objective_value", "margin_worst", "tune_wall_s"):
        assert li[col] == src[col]
    assert json.loads(li["gains"]) == {"k": 0.5}
    assert np.isnan(_row(board, "vfo")["tune_wall_s"])  # not in the tuning table


def test_pairwise_equals_scipy_with_holm_per_scope():
    matrix, tuning = hand_matrix()
    pairs = pairwise_table(matrix, alpha=0.05, min_pairs=8)
    assert set(pairs["family"]) == {"line", "turn", "all"}
    for fam in ("line", "turn", "all"):
        sub = pairs[pairs["family"] == fam]
        assert len(sub) == 3  # every pair of 3 controllers
        for r in sub.itertuples():
            a, b = _costs(matrix, r.a, fam), _costs(matrix, r.b, fam)
            top = 3 * np.abs(np.concatenate([a, b])[np.isfinite(np.concatenate([a, b]))]).max() + 1
            ref = wilcoxon(np.where(np.isfinite(a), a, top), np.where(np.isfinite(b), b, top))
            assert r.p == ref.pvalue and r.statistic == ref.statistic
        np.testing.assert_array_equal(sub["p_holm"].to_numpy(), holm(sub["p"].to_numpy()))
    # with 8 scenarios per family and min_pairs 9, only all families are tested
    assert set(pairwise_table(matrix, min_pairs=9)["family"]) == {"all"}


def _close_pair():
    """li-p1 and vfo alike (costs permuted noise), kanayama worse."""
    rng = np.random.default_rng(11)
    base = rng.uniform(0.05, 0.1, 12)
    costs = {"li-p1": base, "vfo": base * rng.choice([0.95, 1.05], 12),
             "kanayama": base * 3}  # fmt: skip
    return make_matrix(costs, ["a"] * 6 + ["b"] * 6)


def test_the_page_says_when_two_controllers_cannot_be_told_apart(tmp_path):
    matrix = _close_pair()
    pairs = pairwise_table(matrix)
    top = pairs[pairs["family"] == "all"]
    # a is ranked above b: li-p1 and vfo (medians within 5 %) above kanayama
    assert top["b"].iloc[-1] == "kanayama" and set(top["a"]) == {"li-p1", "vfo"}
    row = top[top["b"] != "kanayama"].iloc[0]
    assert row["p_holm"] >= 0.05 and row["verdict"] == "indistinguishable"
    beaten = top[top["b"] == "kanayama"]
    assert set(beaten["verdict"]) == {"li-p1", "vfo"} and (beaten["effect"] > 0).all()
    lb.write_leaderboard(matrix, make_tuning(["li-p1", "vfo", "kanayama"]), tmp_path, {})
    text = (tmp_path / "leaderboard.md").read_text()
    first, second = (LABELS[row["a"]], LABELS[row["b"]])
    want = f"cannot be told apart (Holm-adjusted p ≥ 0.05): {first} and {second} ({fmt(row['p_holm'])})"
    assert want in text
    q = {r.a: fmt(r.p_holm) for r in beaten.itertuples()}
    assert f"VFO beats Kanayama ({q['vfo']})" in text
    assert f"LI p=1 beats Kanayama ({q['li-p1']})" in text


def test_an_unpaired_or_incomplete_matrix_is_refused(tmp_path):
    matrix, tuning = hand_matrix()
    short = matrix.drop(index=matrix[(matrix["controller"] == "vfo")].index[0])
    with pytest.raises(LinterpError, match="not paired.*vfo"):
        lb.write_leaderboard(short, tuning, tmp_path / "out", {})
    with pytest.raises(LinterpError, match="lacks the columns cost"):
        lb.write_leaderboard(matrix.drop(columns="cost"), tuning, tmp_path / "out", {})
    with pytest.raises(LinterpError, match="alpha must be in"):
        lb.write_leaderboard(matrix, tuning, tmp_path / "out", {}, alpha=1.5)
    assert not (tmp_path / "out").exists()


def test_writes_every_file_and_the_same_input_gives_the_same_bytes(tmp_path):
    matrix, tuning = hand_matrix()
    paths = lb.write_leaderboard(matrix, tuning, tmp_path / "one", {"seed": 0})
    assert [p.name for p in paths] == list(lb.OUTPUTS) and all(p.is_file() for p in paths)
    for p in paths:
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == PNG
    board = pd.read_parquet(tmp_path / "one" / "leaderboard.parquet")
    want = add_win_counts(leaderboard_table(matrix, tuning), pairwise_table(matrix))
    pd.testing.assert_frame_equal(board, want)
    text = (tmp_path / "one" / "leaderboard.md").read_text()
    assert table_problems(text) == []
    again = lb.write_leaderboard(matrix, tuning, tmp_path / "two", {"seed": 0})
    for a, b in zip(paths, again, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert not [p for p in (tmp_path / "one").iterdir() if p.name.startswith(".")]


def test_an_error_leaves_no_file(tmp_path, monkeypatch):
    matrix, tuning = hand_matrix()
    import linterp.report.board_figures as figures

    def broken(*args, **kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(figures, "heatmap_figure", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        lb.write_leaderboard(matrix, tuning, tmp_path / "new", {})
    assert not (tmp_path / "new").exists()  # created by the call, removed with it
    old = tmp_path / "old"
    old.mkdir()
    (old / "leaderboard.md").write_text("previous run\n")
    with pytest.raises(RuntimeError, match="figure failed"):
        lb.write_leaderboard(matrix, tuning, old, {})
    assert [p.name for p in old.iterdir()] == ["leaderboard.md"]
    assert (old / "leaderboard.md").read_text() == "previous run\n"


def test_several_test_sets_and_plants_each_get_their_tables(tmp_path):
    a, _ = hand_matrix()
    b = a.assign(test_set="robust")
    c = a.assign(plant="mujoco", cost=a["cost"] * 2)
    matrix = pd.concat([a, b, c], ignore_index=True)
    paths = lb.write_leaderboard(matrix, make_tuning(["li-p1", "vfo", "kanayama"]), tmp_path, {})
    board = pd.read_parquet(paths[0])
    groups = set(zip(board["test_set"], board["plant"], strict=True))
    assert groups == {("nominal", "analytic"), ("robust", "analytic"), ("nominal", "mujoco")}
    assert len(board) == 3 * 3 * 3  # groups × scopes × controllers
    text = (tmp_path / "leaderboard.md").read_text()
    assert text.count("## Test set ") == 3 and "## Test set nominal (mujoco)" in text


def test_the_html_page_is_self_contained(tmp_path):
    matrix, tuning = hand_matrix()
    lb.write_leaderboard(matrix, tuning, tmp_path, {})
    page = (tmp_path / "leaderboard.html").read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) == 5 and all(s.startswith("data:image/png;base64,") for s in imgs)
    assert not re.search(r'(src|href)="(https?:)?//', page)
    assert "<script>" in page and "aria-sort" in page


def test_leaderboard_in_headless_chromium(tmp_path):
    """The page renders in a real browser, shows the leaderboard's numbers as the Parquet
    file holds them, and a click on the effort header sorts the overall table by effort
    (an order other than the rank's). Skipped where no Chromium is installed."""
    import subprocess

    browser = chromium()
    if browser is None:
        pytest.skip("no Chromium installed (apt-get install chromium)")
    matrix, tuning = hand_matrix()
    lb.write_leaderboard(matrix, tuning, tmp_path / "out", {})
    board = pd.read_parquet(tmp_path / "out" / "leaderboard.parquet")
    page = (tmp_path / "out" / "leaderboard.html").read_text()
    probe = (
        "<script>var t = document.querySelector('table'); var h = t.rows[0].cells;"
        "var c = Array.from(h).findIndex(function (x) { return x.textContent === 'effort'; });"
        "h[c].click(); document.body.setAttribute('data-order', Array.from(t.tBodies[0].rows)"
        ".map(function (r) { return r.cells[1].textContent; }).join(','));</script></body>"
    )
    test_page = tmp_path / "probe.html"
    test_page.write_text(page.replace("</body>", probe))
    flags = chromium_flags(tmp_path)
    dom = subprocess.run([browser, *flags, "--dump-dom", test_page.resolve().as_uri()],
                         capture_output=True, text=True, timeout=120, check=True).stdout  # fmt: skip
    top = board[board["family"] == "all"]
    for col in ("median", "p95", "cvar90", "effort", "failure_upper"):
        for v in top[col]:
            assert f"<td>{fmt(v)}</td>" in dom, (col, v)
    expected = ",".join(top.sort_values("effort")["label"])
    assert expected != ",".join(top["label"])  # the click changes the order
    assert f'data-order="{expected}"' in dom


def test_win_counts_and_the_win_loss_matrix_follow_the_verdicts():
    matrix = synthetic_matrix(n_per_family=10, test_sets=("nominal",), seed=1)
    pairs = pairwise_table(matrix, min_pairs=12)  # families of 10: only all is tested
    n = len(IDS)
    assert len(pairs) == n * (n - 1) // 2 and set(pairs["family"]) == {"all"}
    board = add_win_counts(leaderboard_table(matrix, make_tuning(IDS)), pairs)
    top = board[board["family"] == "all"]
    assert (top["wins"] + top["ties"] + top["losses"] == n - 1).all()
    assert (
        top["wins"].sum() == top["losses"].sum() == (pairs["verdict"] != "indistinguishable").sum()
    )
    assert (board[board["family"] != "all"][["wins", "ties", "losses"]] == -1).all().all()
    rank = dict(zip(top["controller"], top["rank"], strict=True))
    assert all(rank[r.a] <= rank[r.b] for r in pairs.itertuples())  # a ranked above b
    names = top["controller"].tolist()
    grid = winloss_grid(pairs, names)
    np.testing.assert_array_equal(grid, -grid.T)
    np.testing.assert_array_equal(np.nansum(grid > 0, axis=1), top["wins"].to_numpy())
    for r in pairs.itertuples():
        i, j = names.index(r.a), names.index(r.b)
        assert grid[i, j] == (
            0 if r.verdict == "indistinguishable" else 1 if r.verdict == r.a else -1
        )


def test_pareto_front_by_hand():
    effort = np.array([1.0, 2.0, 3.0, 2.5, 1.0, np.nan, 0.5])
    cost = np.array([3.0, 2.0, 1.0, 2.5, 4.0, 0.1, np.inf])
    # (2.5, 2.5) is dominated by (2, 2); (1, 4) by (1, 3); NaN and ∞ are never on it
    assert pareto_front(effort, cost).tolist() == [True, True, True, False, False, False, False]
    # a duplicate point does not dominate its twin
    assert pareto_front(np.array([1.0, 1.0]), np.array([2.0, 2.0])).tolist() == [True, True]


def test_leaderboard_from_a_benchmark_directory(tmp_path):
    matrix, tuning = hand_matrix()
    matrix.to_parquet(tmp_path / "matrix.parquet")
    tuning.to_parquet(tmp_path / "tuning.parquet")
    with pytest.raises(LinterpError, match="no benchmark.json"):
        lb.leaderboard_from_dir(tmp_path)
    (tmp_path / "benchmark.json").write_text(json.dumps({"confidence": 0.9, "method": "cmaes"}))
    paths = lb.leaderboard_from_dir(tmp_path)
    board = pd.read_parquet(paths[0])
    k = board[(board["controller"] == "kanayama") & (board["family"] == "all")].iloc[0]
    ci = binomtest(2, 16).proportion_ci(0.9, method="exact")  # the run's confidence
    assert k["failure_high"] == pytest.approx(ci.high, abs=1e-12)
    assert "method cmaes" in (tmp_path / "leaderboard.md").read_text()


def test_one_controller_and_one_that_always_fails(tmp_path):
    fams = ["a"] * 6
    alone = make_matrix({"vfo": np.linspace(0.1, 0.6, 6)}, fams)
    paths = lb.write_leaderboard(alone, make_tuning(["vfo"]), tmp_path / "one", {})
    assert pd.read_parquet(paths[1]).empty
    assert (pd.read_parquet(paths[0])[["wins", "ties", "losses"]] == -1).all().all()
    assert "fewer than two controllers" in (tmp_path / "one" / "leaderboard.md").read_text()
    costs = {"vfo": np.linspace(0.1, 0.6, 6), "rpp": np.full(6, np.inf)}
    m = make_matrix(costs, fams).assign(reversing_share=np.nan)
    lb.write_leaderboard(m, make_tuning(list(costs)), tmp_path / "two", {})
    board = pd.read_parquet(tmp_path / "two" / "leaderboard.parquet")
    rpp = _row(board, "rpp")
    assert np.isinf(rpp["median"]) and np.isnan(rpp["effort"]) and rpp["failures"] == 6
    assert np.isnan(rpp["reversing_share"])
    assert rpp["rank"] == 2 and _row(board, "vfo")["rank"] == 1
    pair = pd.read_parquet(tmp_path / "two" / "pairwise.parquet").iloc[0]
    assert pair["verdict"] == "vfo" and pair["p"] == wilcoxon(np.ones(6), np.zeros(6)).pvalue
    with pytest.raises(LinterpError, match="tuning lacks the column controller"):
        lb.write_leaderboard(m, make_tuning(["vfo"]).drop(columns="controller"), tmp_path, {})
