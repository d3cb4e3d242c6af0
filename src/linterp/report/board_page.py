"""``leaderboard.md``: the leaderboard as Markdown, with the verdicts in words.

Per test set and plant: the overall table, the table per scenario family, the paired
comparisons (every pair's Wilcoxon test, the Holm-adjusted p and the effect size) with a
sentence naming the pairs that cannot be told apart; then the tuning facts and the
figures. Numbers are written by :func:`linterp.report.table1.fmt` (4 significant digits,
∞ for a failure-dominated statistic, — for none), the same as the tests read them.
"""

from __future__ import annotations

import json

from .markdown import cell
from .table1 import fmt

__all__ = ["FIGURES", "leaderboard_markdown"]

FIGURES = (
    ("ecdf.png", "Per-scenario cost per controller (ECDF, log axis; failures in the ∞ column)"),
    ("failure.png", "Failure rate with its Clopper–Pearson interval"),
    ("pareto.png", "Error against effort, the Pareto front marked"),
    ("heatmap.png", "Median cost per controller and scenario family (log colour)"),
    ("winloss.png", "Paired verdicts: win, tie or loss of the row against the column"),
)

_BOARD_HEAD = ("| rank | controller | n | median | P95 | CVaR0.9 | failed | failure rate "
               "[CI] | upper bound | never reached | diverged | reversing share | "
               "time to reach (s) | effort | wins / ties / losses |")  # fmt: skip


def _board_row(r, with_family: bool) -> str:
    cells = [str(int(r.rank)), cell(r.label), str(int(r.n)), fmt(r.median), fmt(r.p95),
             fmt(r.cvar90), str(int(r.failures)),
             f"{fmt(r.failure_rate)} [{fmt(r.failure_low)}, {fmt(r.failure_high)}]",
             fmt(r.failure_upper), str(int(r.never_reached)), str(int(r.diverged)),
             fmt(r.reversing_share), fmt(r.time_to_reach), fmt(r.effort),
             "—" if r.wins < 0 else f"{r.wins} / {r.ties} / {r.losses}"]  # fmt: skip
    if with_family:
        cells.insert(0, cell(r.family))
    return "| " + " | ".join(cells) + " |"


def _board_table(part, with_family: bool) -> list[str]:
    head = ("| family " + _BOARD_HEAD) if with_family else _BOARD_HEAD
    n = head.count("|") - 1
    lines = [head, "|" + "---|" * n]
    return lines + [_board_row(r, with_family) for r in part.itertuples()]


def _pair_table(pairs, labels: dict) -> list[str]:
    lines = ["| a | b | pairs | a better | b better | W | p | Holm p | effect (a) | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in pairs.itertuples():
        verdict = "cannot be told apart" if r.verdict == "indistinguishable" else labels[r.verdict]
        lines.append(
            f"| {cell(labels[r.a])} | {cell(labels[r.b])} | {r.n} | {r.a_better} | "
            f"{r.b_better} | {fmt(r.statistic)} | {fmt(r.p)} | {fmt(r.p_holm)} | "
            f"{fmt(r.effect)} | {cell(verdict)} |"
        )
    return lines


def _grouped(rows: list[tuple[str, str, float]]) -> dict[str, list[str]]:
    """``A beats B (p̃), C (p̃)``-style lists: pairs (first, second, Holm p) grouped by the
    first name, in order of appearance."""
    groups: dict[str, list[str]] = {}
    for first, second, q in rows:
        groups.setdefault(first, []).append(f"{second} ({fmt(q)})")
    return groups


def _verdict_words(pairs, labels: dict, alpha: float, scope: str) -> str:
    """One paragraph: who beats whom (Holm p in brackets), and which pairs cannot be told
    apart."""
    if pairs.empty:
        return f"{scope}: fewer than two controllers, nothing to compare."
    same = pairs[pairs["verdict"] == "indistinguishable"]
    differ = pairs[pairs["verdict"] != "indistinguishable"]
    parts = []
    if len(differ):
        wins = _grouped([(labels[r.verdict], labels[r.b if r.verdict == r.a else r.a], r.p_holm)
                         for r in differ.itertuples()])  # fmt: skip
        parts.append("significant (Holm p): " + "; ".join(
            f"{w} beats {', '.join(v)}" for w, v in wins.items()))  # fmt: skip
    if len(same):
        ties = _grouped([(labels[r.a], labels[r.b], r.p_holm) for r in same.itertuples()])
        parts.append(f"cannot be told apart (Holm-adjusted p ≥ {alpha:g}): " + "; ".join(
            f"{a} and {', '.join(v)}" for a, v in ties.items()))  # fmt: skip
    return f"{scope}: " + ". ".join(parts) + "."


def _pairs_section(pairs, labels: dict, alpha: float, level: str) -> list[str]:
    lines = [f"{level} Paired comparisons", ""]
    top = pairs[pairs["family"] == "all"]
    lines += _pair_table(top, labels) + [""]
    lines += [_verdict_words(top, labels, alpha, "All families"), ""]
    for fam in dict.fromkeys(pairs["family"]):
        if fam != "all":
            sub = pairs[pairs["family"] == fam]
            lines += [_verdict_words(sub, labels, alpha, f"Family {cell(fam)}"), ""]
    return lines


def _group_section(ts, plant, part, pairs, alpha: float) -> list[str]:
    labels = dict(zip(part["controller"], part["label"], strict=False))
    top = part[part["family"] == "all"]
    lines = [f"## Test set {cell(ts)} ({cell(plant)})", "", "### All families", ""]
    lines += _board_table(top, with_family=False) + ["", "### Per scenario family", ""]
    lines += _board_table(part[part["family"] != "all"], with_family=True) + [""]
    return lines + _pairs_section(pairs, labels, alpha, "###")


def _gains(text) -> str:
    try:
        gains = json.loads(text)
    except (TypeError, ValueError):
        return "—"
    return ", ".join(f"{k} = {fmt(float(v))}" for k, v in gains.items())


def _yes_no(v) -> str:
    if v is None or (isinstance(v, float) and v != v):  # absent from the tuning table
        return "—"
    return "yes" if bool(v) else "no"


def _tuning_section(board) -> list[str]:
    rows = board.drop_duplicates("controller").sort_values("controller")
    lines = ["## Tuning", "",
             "| controller | gains | objective | value | margin worst | cliff | margin distance "
             "| tuning wall time (s) |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows.itertuples():
        cliff = _yes_no(r.margin_cliff)
        lines.append(
            f"| {cell(r.label)} | {cell(_gains(r.gains))} | {cell(r.objective)} | "
            f"{fmt(r.objective_value)} | {fmt(r.margin_worst)} | {cliff} | "
            f"{cell(_gains(r.margin_distance))} | {fmt(r.tune_wall_s)} |"
        )
    return lines + [""]


def _intro(meta: dict, alpha: float, confidence: float) -> list[str]:
    facts = [f"{k} {meta[k]}" for k in ("train_set", "method", "budget", "seed", "cost")
             if k in meta]  # fmt: skip
    return [
        "# Benchmark leaderboard",
        "",
        ("Run: " + ", ".join(str(f) for f in facts) + ".") if facts else "",
        "",
        "Every controller ran the same scenarios of each test set. A failed run (diverged or "
        "never reached) counts as a cost of ∞: it raises the median, the P95 and the CVaR "
        f"once it reaches their share of the runs. Failure intervals are exact (Clopper–Pearson) "
        f"at {confidence:g}; the upper bound is one-sided at {confidence:g}. Paired tests: "
        f"Wilcoxon signed-rank, Holm-corrected per test set and scope, α = {alpha:g}; the "
        "effect is the matched-pairs rank-biserial correlation, > 0 when a costs less.",
        "",
    ]


def leaderboard_markdown(board, pairs, meta: dict, alpha: float, confidence: float) -> str:
    """The page's Markdown; the figures (:data:`FIGURES`) are linked beside it."""
    lines = _intro(meta, alpha, confidence)
    for (ts, plant), part in board.groupby(["test_set", "plant"], sort=True):
        sub = pairs[(pairs["test_set"] == ts) & (pairs["plant"] == plant)]
        lines += _group_section(ts, plant, part, sub, alpha)
    lines += _tuning_section(board)
    lines += ["## Figures", ""]
    for name, caption in FIGURES:
        lines += [f"{caption}:", "", f"![{caption}]({name})", ""]
    return "\n".join(lines)
