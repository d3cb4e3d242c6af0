"""The evaluation workflow at a tiny size: the stratified objective of a robust run is
the hand aggregation of its own matrix; the common window opens where the last tuned
controller reached."""

from __future__ import annotations

import numpy as np
import pandas as pd

from linterp.scenario.config import load_config
from linterp.scenario.sets import parse_scenario_set
from linterp.tuning.evaluation import Entry, family_rows, tune_entry, validate_entries
from linterp.tuning.objectives import cvar

TOML = """
[set]
name = "tiny"
Ts = 0.1
duration = 8.0
window = "late:3:8"

[[trajectory]]
kind = "line"
speed = 0.2

[[trajectory]]
kind = "circle"
radius = 1.2
speed = 0.2

[initial]
offset = [0.05, 0.3]
heading_error = [-0.3, 0.3]
at_rest = 0.5

[mismatch]
gain_V = [-0.3, -0.1]

[families]
aggregate = "max"
stratify = true
"""


def test_robust_run_objective_is_the_stratified_aggregate(tmp_path):
    from linterp.api import robust_tune

    path = tmp_path / "tiny.toml"
    path.write_text(TOML)
    run = robust_tune(p=1, scenario_set=str(path), n=6, n_scenarios=6, cost="window",
                      out=tmp_path / "out", jobs=1, backend="sequential")[0]  # fmt: skip
    m = pd.read_parquet(tmp_path / "out" / "tune_tiny_li_p1_matrix.parquet")
    labels = run.meta["families"]["labels"]
    assert run.meta["window"] == "late:3:8" and len(labels) == 6
    C = m["cost_window"].to_numpy().reshape(6, 6)
    lab = np.array(labels)
    want = np.max([cvar(C[:, lab == f], 0.9) for f in sorted(set(labels))], axis=0)
    got = run.candidates["objective"].to_numpy()
    np.testing.assert_allclose(got, want, rtol=1e-12)
    for f in set(labels):
        assert f"family:{f}" in run.candidates


def test_common_window_and_family_rows():
    sset = parse_scenario_set(__import__("tomllib").loads(TOML))
    cfg = load_config("configs/table1.toml")
    a = tune_entry(sset, cfg, 0, None, n=4, n_scenarios=4, with_margin=False)
    b = tune_entry(sset, cfg, 1, "conditional", n=4, n_scenarios=4, with_margin=False)
    given = Entry("p=0", 0, None, "Table 1", np.array([[0.9]]))
    labels = validate_entries(sset, cfg, [a, b, given], n_scenarios=8)
    ra, rb = a.validation["reached_at"], b.validation["reached_at"]
    ok = (ra >= 0) & (rb >= 0)
    assert ok.any()
    for e in (a, b, given):  # the Table 1 entry is judged on the tuned ones' window
        assert np.all(np.isfinite(e.validation["cost_common"][ok]))
        assert np.all(np.isinf(e.validation["cost_common"][~ok]))
    # the common window opens at the later reach: it sums fewer samples than a's own
    # window from reach
    reach_cost = _reach_cost(a, sset, cfg)
    assert np.all(a.validation["cost_common"][ok] <= reach_cost[ok] * (1 + 1e-12))
    rows = family_rows(sset, [a, b, given], labels, sset.Ts)
    fams = {r["family"] for r in rows}
    assert fams == set(labels) | {"all"}
    allrow = [r for r in rows if r["controller"] == a.label and r["family"] == "all"][0]
    assert allrow["n"] == 8 and allrow["median"] == float(
        np.quantile(a.validation["cost_window"], 0.5, method="higher")
    )


def _reach_cost(e, sset, cfg):
    from linterp.scenario.sets import VALIDATION_STREAM
    from linterp.tuning.robust import evaluate

    res = evaluate(sset, "li", e.p, e.draws, cfg, n_scenarios=8, seed=0, stream=VALIDATION_STREAM)
    return res.matrix("cost_reach")[0]
