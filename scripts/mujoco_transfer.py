"""Sim-to-sim transfer: robust gains tuned on the analytic Pioneer, validated on MuJoCo.

For each controller's robust gains (the best cvar:0.9 row of ``make robust-tune``'s
``tune_robust-v1_*_candidates.parquet`` in --gains), held-out validation on the same fresh
scenarios of the 'robust-v1' set (the former 'robust', which ``make robust`` tunes on;
validation stream, seed 0) twice: on the analytic Pioneer
(the set's θ spread) and on the MuJoCo P3-AT (the spread mapped onto friction, mass,
wheel radius and track, docs/mujoco.md), with the MuJoCo model of --model. Writes the
validation files to --out and a markdown table (diverged, never reached, median, 95th
percentile on each plant) to --out/transfer_{model}.md, atomically. Usage:

    PYTHONPATH=src python scripts/mujoco_transfer.py --n-scenarios 200 --model fast
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

from linterp.api import validate
from linterp.io.results import atomic_path, read_frame

LABELS = ["li_p0", "li_p1", "li_p2", "vfo_p0", "kanayama_p0", "li_p1_conditional",
          "li_p2_conditional"]  # fmt: skip
MODELS = {
    "reference": {},
    "fast": {"timestep": 0.005, "effective_track": 0.7399},
}


def _set_hash() -> str:
    """The first 16 hex digits of the sha256 of the packaged 'robust-v1' set's TOML: which
    scenarios these were, whatever the set is later renamed or changed to."""
    import hashlib
    from importlib import resources

    toml = resources.files("linterp").joinpath("data/scenario_sets/robust-v1.toml").read_bytes()
    return hashlib.sha256(toml).hexdigest()[:16]


def _num(v) -> str:
    """A cost to 4 digits; None or +inf (over half, or 5 %, of the runs infinite) as ∞."""
    return "∞" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _cells(stem: Path) -> tuple[str, dict]:
    """(the table cells of one validation, its JSON summary): diverged, never reached, the
    reach cost's median and P95, then the whole-run cost's median and P95 over the runs
    that did not diverge (finite for a follower that trails the clock and never reaches)."""
    summary = json.loads(stem.with_name(stem.name + ".json").read_text())
    table, _ = read_frame(stem.with_name(stem.name + ".parquet"))
    whole = table.loc[table["status"] != "diverged", "cost_whole"]
    never = summary["infinite_cost"] - summary["diverged"]
    cells = [summary["diverged"], never, _num(summary["median"]), _num(summary["p95"]),
             _num(whole.median()), _num(whole.quantile(0.95))]  # fmt: skip
    return " | ".join(str(c) for c in cells), summary


def validation_files(out: Path, label: str, model: str, benchmark: Path | None = None):
    """(analytic, MuJoCo) validation files of one gains label, without suffix: this
    script's own, or with ``benchmark`` a ``linterp benchmark --physics mujoco`` run's
    (``label`` a controller id, the test set 'robust-v1')."""
    if benchmark is None:
        return out / f"validate_{label}_pioneer", out / f"validate_{label}_mujoco_{model}"
    stem = benchmark / "steps" / "validate" / f"validate_validate-{label}-robust-v1"
    return Path(f"{stem}-analytic"), Path(f"{stem}-mujoco")


def _row_from_files(out: Path, label: str, model: str, benchmark: Path | None = None,
                    wall: str | None = None):  # fmt: skip
    """(table row or None, MuJoCo summary) from the files of a run; ``wall`` the last
    cell (default: the MuJoCo validation's own wall time)."""
    fa, fm = validation_files(out, label, model, benchmark)
    if not fm.with_name(fm.name + ".json").exists():
        return None, None
    (ana, _), (mj_cells, mj) = _cells(fa), _cells(fm)
    gains_txt = ", ".join(f"{k}={v:.4g}" for k, v in mj["gains"].items())
    wall = wall or f"{mj['wall_time_s']:.0f} s"
    return f"| {label} | {gains_txt} | {ana} | {mj_cells} | {wall} |", mj


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=Path, default=Path("results/robust"))
    ap.add_argument("--out", type=Path, default=Path("results/mujoco/transfer"))
    ap.add_argument("--n-scenarios", type=int, default=200)
    ap.add_argument("--model", choices=sorted(MODELS), default="fast")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--labels", default=",".join(LABELS))
    ap.add_argument(
        "--from-files",
        action="store_true",
        help="no runs: the table from the validation files already in --out",
    )
    ap.add_argument(
        "--benchmark",
        type=Path,
        help="no runs: the table from this `linterp benchmark --physics mujoco` directory "
        "(trained and tested on robust-v1); --labels are its controller ids",
    )
    ap.add_argument("--table", help="file name of the table in --out (transfer_{model}.md)")
    a = ap.parse_args()
    rows, versions = [], {}
    for label in a.labels.split(","):
        if a.from_files or a.benchmark:
            row, mj = _row_from_files(a.out, label, a.model, a.benchmark)
            if row:
                rows.append(row)
                versions = mj["versions"]
            continue
        row, versions = _run_label(a, label)
        rows.append(row)
        print(rows[-1], flush=True)
    _write_table(a, rows, versions)


def _run_label(a, label: str) -> tuple[str, dict]:
    """Validate one gains label on both plants: (its table row, the library versions)."""
    gains = a.gains / f"tune_robust-v1_{label}_candidates.parquet"
    common = dict(gains=gains, scenario_set="robust-v1", best=True, n_scenarios=a.n_scenarios,
                  seed=0, out=a.out)  # fmt: skip
    validate(**common, label=f"{label}_pioneer")
    t0 = time.perf_counter()
    opts = MODELS[a.model] | {"nthread": a.threads}
    validate(**common, label=f"{label}_mujoco_{a.model}", plant="mujoco", plant_options=opts)
    wall, load = time.perf_counter() - t0, os.getloadavg()[0]
    row, mj = _row_from_files(a.out, label, a.model, wall=f"{wall:.0f} s (load {load:.1f})")
    return row, mj["versions"]


def _write_table(a, rows: list, versions: dict) -> None:
    cols = "diverged | never reached | median | P95 | whole-run median | whole-run P95"
    head = (f"| gains | values | analytic: {cols} | MuJoCo: {cols} | MuJoCo wall time |\n"
            "|---|---|" + "---|" * 13)  # fmt: skip
    source = (
        f"the gains of `linterp benchmark` in {a.benchmark} (each controller tuned on robust-v1 "
        "as its benchmark.json says)"
        if a.benchmark
        else f"the best cvar:0.9 rows of {a.gains}"
    )
    text = (
        f"# Sim-to-sim transfer of the robust gains (MuJoCo model: {a.model})\n\n"
        f"{a.n_scenarios} fresh scenarios of 'robust-v1' (validation stream, seed 0; the set's "
        f"TOML has sha256 {_set_hash()}…), the same on "
        "both plants; cost eq. (25) from reaching 0.05 m (∞: more than half, or 5 %, of the "
        "runs never reached), and over the whole run for the runs that did not diverge; "
        "MuJoCo options "
        f"{MODELS[a.model] or 'the reference model'}; gains: {source}; versions {versions}. "
        "Generated by scripts/mujoco_transfer.py.\n\n" + head + "\n" + "\n".join(rows) + "\n"
    )
    path = a.out / (a.table or f"transfer_{a.model}.md")
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
