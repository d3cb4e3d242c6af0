"""CI check of a reproduced Table 1 (run by .ci/run after `make table1`).

Fails (exit 1) unless, in the given results directory:
* tune_li_lsq_p0/1/2.parquet exist with n = 1000 runs each, stable V law, the same seed;
* the minimum cost strictly decreases from p = 0 to 1 to 2 (the paper's claim);
* no stable-law run diverged;
* every row's roots lie in the configured (a, b) and its gains satisfy eqs. (26)–(27)
  (p = 0: k = r1), typed in below independently of linterp.gains;
* the paper-law files hold the `paper` law with the same seed, n and roots;
* report.md (with Table 1 and Fig. 2) was written and its Table 1 minima are the files';
* with ``--against DIR`` (the committed results): the stable-law costs and statuses
  reproduce those in DIR.

Usage: python .ci/check_table1.py RESULTS_DIR [--against COMMITTED_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from linterp.errors import LinterpError
from linterp.report.table1 import fmt
from linterp.io.results import read_tune

# Reproduction tolerance against the committed costs of the stable law: its closed loop
# contracts, so one-ulp differences between libm/compilers stay within 1e-12 relative
# (docs/compiled-loop.md: the compiled loop against the numpy reference, at most 8e-13);
# on one machine the compiled loop reproduces them bit for bit.
REPRO_RTOL = 1e-12


def expected_gains(r: np.ndarray, Ts: float) -> dict[str, np.ndarray]:
    """Eqs. (26)–(27) typed in from the paper, independent of linterp.gains."""
    if r.shape[1] == 1:
        return {"k": r[:, 0]}
    if r.shape[1] == 2:
        r1, r2 = r.T
        return {"k": r1 * r2, "K1": (-r1 - r2 + r1 * r2 + 1) / Ts}
    r1, r2, r3 = r.T
    return {
        "k": r1 * r2 * r3,
        "K1": (2 * r1 * r2 * r3 + 1 - r1 * r2 - r1 * r3 - r2 * r3) / Ts,
        "K2": (-r1 - r2 - r3 - r1 * r2 * r3 + 1 + r1 * r2 + r1 * r3 + r2 * r3) / Ts**2,
    }


def gain_tolerance(j: int, Ts: float) -> float:
    """Absolute rounding bound for K_j: the formulas sum ≤ 8 terms of size ≤ 3 (the
    roots are < 1) whose result can be as small as 0.01³, then divide by Ts^j."""
    return 8 * 3 * 4 * np.finfo(float).eps / Ts**j


def main(directory: str, against: str | None = None) -> int:
    d = Path(directory)
    failures: list[str] = []
    mins = {}
    seeds = set()
    frames = {}
    for p in (0, 1, 2):
        try:
            df, meta = read_tune(d / f"tune_li_lsq_p{p}.parquet")
        except LinterpError as exc:
            print(f"FAIL: {exc}", file=sys.stderr)
            return 1
        frames[p] = df
        missing = [c for c in ["cost", "status", *(f"r{i + 1}" for i in range(p + 1)),
                               "k", *(f"K{j}" for j in range(1, p + 1))] if c not in df]  # fmt: skip
        if missing:
            print(f"FAIL: tune_li_lsq_p{p}.parquet lacks columns {missing}", file=sys.stderr)
            return 1
        seeds.add(meta["seed"])
        if len(df) != 1000 or meta["n"] != 1000:
            failures.append(f"p={p}: {len(df)} rows, expected 1000")
        if meta["v_law"] == "paper":
            failures.append(f"p={p}: tune_li_lsq_p{p}.parquet holds the paper law, not a stable one")
        ndiv = int((df["status"] == "diverged").sum())
        if ndiv:
            failures.append(f"p={p}: {ndiv} stable-law runs diverged")
        r = df[[f"r{i + 1}" for i in range(p + 1)]].to_numpy()
        Ts = meta["config"]["simulation"]["Ts"]
        a, b = meta["config"]["tuning"]["root_low"], meta["config"]["tuning"]["root_high"]
        if not ((r > a) & (r < b)).all():
            failures.append(f"p={p}: roots outside ({a}, {b}): [{r.min():.6g}, {r.max():.6g}]")
        gains_ok = True
        for name, want in expected_gains(r, Ts).items():
            got = df[name].to_numpy()
            j = 0 if name == "k" else int(name[1:])
            err = np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300))
            if not np.allclose(got, want, rtol=1e-12, atol=gain_tolerance(j, Ts)):
                failures.append(f"p={p}: {name} violates eqs. (26)-(27), max rel. error {err:.3g}")
                gains_ok = False
        mins[p] = float(df["cost"].min())
        verdict = "satisfy" if gains_ok else "VIOLATE"
        print(f"p={p}: min C = {mins[p]:.6g}, diverged {ndiv}/{len(df)}, gains {verdict} (26)-(27)")
    if len(seeds) != 1:
        failures.append(f"the three files have different seeds {sorted(seeds)}")
    if not mins[0] > mins[1] > mins[2]:
        failures.append(f"minimum cost does not strictly decrease with p: {mins}")
    for p in (0, 1, 2):
        try:
            q, qmeta = read_tune(d / f"tune_li_paper_p{p}.parquet")
        except LinterpError as exc:
            failures.append(str(exc))
            continue
        if qmeta["v_law"] != "paper" or len(q) != len(frames[p]) or qmeta["seed"] not in seeds:
            failures.append(f"tune_li_paper_p{p}.parquet: not the paper law with the same seed and n")
            continue
        roots = [f"r{i + 1}" for i in range(p + 1)]
        if not np.array_equal(q[roots].to_numpy(), frames[p][roots].to_numpy()):
            failures.append(f"tune_li_paper_p{p}.parquet: different roots than tune_li_lsq_p{p}.parquet")
        print(f"p={p}: paper law diverged {int((q['status'] == 'diverged').sum())}/{len(q)}")
    rep = d / "report" / "report.md"
    if not rep.exists() or "## Table 1" not in rep.read_text():
        failures.append("report/report.md with Table 1 missing")
    else:
        table = rep.read_text().split("## Table 1")[1].split("\n## ")[0]
        for p in (0, 1, 2):
            if f"| {p} | {fmt(mins[p])} |" not in table:
                failures.append(f"report.md Table 1 does not give min C = {fmt(mins[p])} for p={p}")
    if against is not None:
        for p in (0, 1, 2):
            try:
                ref, _ = read_tune(Path(against) / f"tune_li_lsq_p{p}.parquet")
            except LinterpError as exc:
                failures.append(f"--against: {exc}")
                continue
            got = frames[p]
            same_status = len(ref) == len(got) and (ref["status"] == got["status"]).all()
            if not same_status or not np.allclose(
                got["cost"], ref["cost"], rtol=REPRO_RTOL, atol=0
            ):
                failures.append(
                    f"p={p}: costs differ from the committed {against}/tune_li_lsq_p{p}.parquet"
                )
            else:
                print(f"p={p}: reproduces the committed costs (rtol {REPRO_RTOL:g})")
        paper_against(d, Path(against), failures)
    for fig in ("fig2.png", "fig2_paper_law.png"):
        f = d / "report" / fig
        if not f.exists() or f.stat().st_size == 0:
            failures.append(f"report/{fig} missing or empty")
    for f in failures:
        print(f"FAIL: {f}", file=sys.stderr)
    if not failures:
        print(f"Table 1 check passed: min C p0 {mins[0]:.4g} > p1 {mins[1]:.4g} > p2 {mins[2]:.4g}")
    return 1 if failures else 0


def paper_against(d: Path, against: Path, failures: list) -> None:
    """The literal paper law against the committed tables: the same status and divergence
    step for every run. Its costs are not compared: eq. (10) divides by sin(alpha') and
    amplifies one-ulp differences of atan2 (docs/compiled-loop.md)."""
    for p in (0, 1, 2):
        try:
            ref, _ = read_tune(against / f"tune_li_paper_p{p}.parquet")
            got, _ = read_tune(d / f"tune_li_paper_p{p}.parquet")
        except LinterpError as exc:
            failures.append(f"--against: {exc}")
            continue
        same = len(ref) == len(got) and (ref["status"] == got["status"]).all()
        if not (same and (ref["diverged_at"] == got["diverged_at"]).all()):
            failures.append(f"p={p}: paper-law statuses differ from the committed table")
        else:
            print(f"p={p}: paper law reproduces every status and divergence step")


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) == 3 and args[1] == "--against":
        sys.exit(main(args[0], against=args[2]))
    if len(args) != 1:
        sys.exit("usage: python .ci/check_table1.py RESULTS_DIR [--against COMMITTED_DIR]")
    sys.exit(main(args[0]))
