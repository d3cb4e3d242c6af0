"""The report's evaluation: the claims judged from the per-family table it reads, the
margins of the Table 1 optima it reports, and the cliff flag."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers import small_config

from linterp.io.results import write_tune
from linterp.report.evaluation import (
    evaluation_section,
    judge_claims,
    margin_lines,
    table1_margins,
)
from linterp.report.table1 import make_report
from linterp.tuning import tune
from linterp.tuning.margin import STEPS, margin, table1_cost

_COLS = {"n": 10, "cvar0.9": 1.0, "median_common": 0.5, "cvar0.9_common": 1.0, "diverged": 0,
         "reversing_share": 0.0, "saturated_share": 0.0, "time_to_reach_median": 1.0}  # fmt: skip


def _row(s, window, ctrl, gains, fam, median, peak=0.05, infinite=0):
    return {"set": s, "window": window, "controller": ctrl, "gains": gains, "family": fam,
            "unpassable": False, "median": median, "infinite": infinite,
            "peak_error_median": peak} | _COLS  # fmt: skip


def _rows(s="q", window="reach"):
    """One family 'f' and 'all' (the same numbers): Table 1, robust and conditional."""
    spec = [
        ("p=0", "Table 1", 0.1, 0.05, 0), ("p=1", "Table 1", 0.5, 0.05, 0),
        ("p=2", "Table 1", np.inf, 0.05, 3),
        ("p=0", "robust", 0.3, 0.05, 0), ("p=1", "robust", 0.2, 0.05, 0),
        ("p=2", "robust", 0.1, 0.05, 0), ("p=1, conditional", "robust", 0.05, 0.05, 0),
        ("p=2, conditional", "robust", 0.08, 0.2, 0), ("VFO", "robust", 0.21, 0.05, 0),
    ]  # fmt: skip
    return [_row(s, window, c, g, f, m, pk, inf) for f in ("f", "all") for c, g, m, pk, inf in spec]


# by hand from _rows: robust 0.3 > 0.2 > 0.1, VFO 0.21 within 1.25 x of 0.2, every peak
# <= 0.1 m and no infinite run; Table 1 p = 2 never finite in 3 runs; with conditional
# integration 0.05 < 0.08 (no fall, p = 2 not lowest), VFO 4.2 x p = 1's, a 0.2 m peak
HAND = {
    "Table 1": ("fails", "fails", "fails", "—"),
    "robust": ("holds", "holds", "holds", "holds"),
    "robust, conditional": ("fails", "fails", "fails", "fails"),
}


def _claims_in(text: str, s: str) -> dict:
    part = text.split(f"### `{s}`")[1].split("Claims by validation median")[1].split("\n### ")[0]
    out = {}
    for ln in part.splitlines():
        c = [x.strip() for x in ln.strip("|").split("|")]
        if len(c) == 9 and c[0] in ("f", "all"):
            out[(c[0], c[1])] = tuple(c[5:])
    return out


def test_the_reports_claims_match_a_hand_computation_from_the_table_it_reads(tmp_path):
    (tmp_path / "evaluation").mkdir()
    rows = _rows() + _rows("w", "whole")
    pd.DataFrame(rows).to_csv(tmp_path / "evaluation" / "evaluation.csv", index=False)
    text = evaluation_section(tmp_path, {}, {})
    assert "## The evaluation" in text and "## Margins" not in text  # no Table 1 files given
    got = _claims_in(text, "q")
    assert got == {(f, g): v for f in ("f", "all") for g, v in HAND.items()}
    # on a whole-run window "reach and follow" is not judged (the approach is in it)
    whole = _claims_in(text, "w")
    assert {v[2] for v in whole.values()} == {"—"}
    assert whole[("f", "robust")][:2] == ("holds", "holds")
    # the family table shows every family's median / CVaR
    assert "| p=2 | robust | 0.1 / 1 | 0.1 / 1 | 0.5 / 1 | 0.000 | 0 |" in text


def test_judge_claims_reads_nan_as_not_lowest_and_needs_three_controllers():
    rows = pd.DataFrame([_row("q", "reach", "p=0", "robust", "f", 0.3),
                         _row("q", "reach", "p=1", "robust", "f", 0.2)])  # fmt: skip
    r = judge_claims(rows).set_index("gains").loc["robust"]
    assert not r["cost falls with p"] and not r["C3 lowest (of the LI)"]
    assert not r["all reach and follow"] and not r["C4 similar to C2 (1.25x)"]  # no p=2, no VFO


def _cliff(at: float):
    """A cost that is 1 + (x − 0.8)² below ``at`` and +inf from there on (a cliff)."""

    def cost(x):
        x = np.atleast_2d(x)[:, 0]
        return np.where(x < at, 1.0 + (x - 0.8) ** 2, np.inf)

    return cost


def test_the_margin_flag_on_a_synthetic_cliff_shows_in_the_report():
    frames = {0: pd.DataFrame({"r1": [0.7, 0.8995], "cost": [2.0, 1.0]})}
    near = table1_margins(frames, {0: {}}, cost_of=lambda p, meta: _cliff(0.9))
    far = table1_margins(frames, {0: {}}, cost_of=lambda p, meta: _cliff(0.99))
    assert near[0]["point"] == [0.8995]  # the optimum is the lowest-cost row
    # the cliff is 0.9 / 0.8995 − 1 = 0.056 % up: inside the ±0.5 % ball
    assert near[0]["margin"].flagged and not far[0]["margin"].flagged
    up = STEPS[np.flatnonzero(0.8995 * (1 + STEPS) >= 0.9)[0]]
    assert near[0]["margin"].distance["r1"] == (np.inf, up)
    line = [ln for ln in margin_lines(near) if ln.startswith("| Table 1 p=0")][0]
    assert "| **yes** |" in line and "r1=0.8995" in line
    line = [ln for ln in margin_lines(far) if ln.startswith("| Table 1 p=0")][0]
    assert "| no |" in line


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("res")
    for p in (0, 1):
        write_tune(tune(small_config(), p, n=8, seed=0, jobs=1), d)
    return make_report(d, tmp_path_factory.mktemp("rep"), paper_law=False).read_text(), d


def test_the_report_gives_the_margins_of_its_table1_optima(small_report):
    import pyarrow.parquet as pq

    text, d = small_report
    part = text.split("## Margins of the optima")[1]
    assert "## The evaluation" not in text  # no RESULTS/evaluation: only the margins
    for p in (0, 1):
        df = pq.read_table(d / f"tune_li_lsq_p{p}.parquet").to_pandas()
        row = df.loc[df["cost"].idxmin()]
        names = [f"r{j + 1}" for j in range(p + 1)]
        m = margin(table1_cost(p, small_config()), [row[c] for c in names], names=names)
        line = [ln for ln in part.splitlines() if ln.startswith(f"| Table 1 p={p} |")][0]
        assert f"| {m.cost:.4g} | {m.worst_in_ball:.4g} |" in line
        assert ("**yes**" in line) == m.flagged


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("set,window\nq,reach\n", "has no column 'controller'"),
        (b"\xff\xfe\x00bad", "cannot be read"),
    ],
)
def test_a_bad_evaluation_table_is_one_error_line(tmp_path, content, fragment):
    from linterp.errors import LinterpError

    (tmp_path / "evaluation").mkdir()
    f = tmp_path / "evaluation" / "evaluation.csv"
    f.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(LinterpError, match=fragment):
        evaluation_section(tmp_path, {}, {})
