"""Benchmark of the compiled closed-loop kernel against a scalar C program (issue 14).

Run by ``make bench`` (never by the tests). It compiles benchmarks/table1_scalar.c with
``cc -O3``, writes the root sets linterp draws for the Table 1 workload (the same
``tuning.draw`` draws as ``linterp tune``) to files the C program reads, checks that the
C costs agree with linterp's to 1e-9 relative (a disagreement aborts before any time is
reported), and then measures, each as the median of ``--runs`` runs (min–max beside it),
C and linterp interleaved so that both see the same machine load:

a. whole process: ``linterp tune --p 0,1,2 --n 1000 --jobs 2`` (start-up, imports, the
   numba cache, the Parquet files: everything) against the whole C process;
b. throughput, p = 2, n = 1e5, costs-only, ``tuning.tune(..., jobs=2)`` in a warm process,
   against the C program on one core for the same n;
c. the same with jobs = 1 against jobs = 2 (the scaling of the numba threads);
d. peak resident memory of the ``linterp tune`` command (costs-only, the table streamed to
   Parquet; parent and workers) at n = 1e6 against n = 1e5, on the Table 1 scenario cut
   to ``--memory-steps`` samples (20) so that the table, not the horizon, is measured.

The machine's load average is recorded at the start of every measurement (the machine
may be shared). Without ``cc`` the C comparisons are skipped and the report says so.
Writes benchmarks/results/bench_kernel.json and docs/performance-kernel.md's table of numbers.

Usage: PYTHONPATH=src python benchmarks/bench_kernel.py [--runs 5] [--only a,b,c,d]
       [--n-throughput 100000] [--n-memory 100000,1000000] [--memory-steps 20] [--out benchmarks/results/bench_kernel.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "configs" / "table1.toml"
REL_TOL = 1e-9


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    return env


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _stats(times: list[float]) -> dict:
    return {
        "median": statistics.median(times),
        "min": min(times),
        "max": max(times),
        "runs": [round(t, 4) for t in times],
    }


def _write_roots(path: Path, p: int, draws: np.ndarray) -> Path:
    with path.open("wb") as f:
        f.write(np.array([p, draws.shape[0]], dtype=np.int32).tobytes())
        f.write(np.ascontiguousarray(draws, dtype=float).tobytes())
    return path


def _compile_c(tmp: Path) -> Path | None:
    cc = shutil.which("cc")
    if cc is None:
        return None
    exe = tmp / "table1_scalar"
    subprocess.run([cc, "-O3", "-o", str(exe), str(HERE / "table1_scalar.c"), "-lm"], check=True)
    return exe


def _run_c(exe: Path, out: Path, roots: list[Path]) -> tuple[float, float, np.ndarray]:
    """(whole-process wall time, the program's own simulation time, costs)."""
    t0 = time.perf_counter()
    res = subprocess.run([str(exe), str(out), *map(str, roots)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"C reference failed: {res.stderr.strip()}")
    return wall, float(res.stdout.strip()), np.fromfile(out)


def _agree(c_costs: np.ndarray, ours: np.ndarray, what: str) -> float:
    """Max relative difference; aborts unless ≤ REL_TOL and the same runs are finite."""
    fin_c, fin_o = np.isfinite(c_costs), np.isfinite(ours)
    if not np.array_equal(fin_c, fin_o):
        raise SystemExit(f"{what}: C and linterp disagree on which runs diverged")
    if not fin_c.any():
        return 0.0
    rel = float(np.max(np.abs(c_costs[fin_c] - ours[fin_o]) / np.abs(ours[fin_o])))
    if rel > REL_TOL:
        raise SystemExit(f"{what}: C and linterp costs differ by {rel:.3g} relative (> {REL_TOL})")
    return rel


def _tune_cmd(out: Path) -> list[str]:
    return [sys.executable, "-m", "linterp", "tune", "--p", "0,1,2", "--n", "1000", "--jobs", "2",
            "--config", str(CONFIG), "--out", str(out), "--quiet"]  # fmt: skip


def _tune_costs(out: Path) -> np.ndarray:
    import pyarrow.parquet as pq

    return np.concatenate(
        [
            pq.read_table(out / f"tune_li_lsq_p{p}.parquet", columns=["cost"])["cost"].to_numpy()
            for p in (0, 1, 2)
        ]
    )


def bench_whole(exe, tmp: Path, roots: list[Path], runs: int) -> dict:
    """(a) the whole ``linterp tune`` process against the whole C process, interleaved."""
    ours, c_wall, c_sim, loads = [], [], [], []
    agree = None
    cold_dir = tmp / "numba-cache-cold"
    env_cold = dict(_env(), NUMBA_CACHE_DIR=str(cold_dir))
    t0 = time.perf_counter()  # a fresh numba cache: what the very first run costs
    subprocess.run(_tune_cmd(tmp / "cold"), env=env_cold, check=True, capture_output=True)
    cold = time.perf_counter() - t0
    for r in range(runs):
        loads.append(_load())
        out = tmp / f"whole{r}"
        t0 = time.perf_counter()
        subprocess.run(_tune_cmd(out), env=_env(), check=True, capture_output=True)
        ours.append(time.perf_counter() - t0)
        if exe is not None:
            w, s, costs = _run_c(exe, tmp / "c_whole.bin", roots)
            c_wall.append(w)
            c_sim.append(s)
            if agree is None:
                agree = _agree(costs, _tune_costs(out), "Table 1 workload (linterp tune)")
    res = {
        "linterp_s": _stats(ours),
        "load_at_start": loads,
        "cold_cache_first_run_s": round(cold, 3),
    }
    if exe is not None:
        res |= {
            "c_process_s": _stats(c_wall),
            "c_simulation_s": _stats(c_sim),
            "max_rel_diff": agree,
        }
        res["ratio"] = res["linterp_s"]["median"] / res["c_process_s"]["median"]
    return res


def bench_throughput(exe, tmp: Path, n: int, runs: int) -> dict:
    """(b) jobs 2 in a warm process against C on one core; (c) jobs 1 against jobs 2."""
    from linterp import tuning
    from linterp.scenario.config import load_config

    cfg = load_config(CONFIG)
    roots = _write_roots(tmp / "roots_thr.bin", 2, tuning.draw(tuning.resolve_run(cfg, 2, n=n, seed=cfg.get("tuning.seed"))))
    for jobs in (1, 2):  # warm: numba cache loaded, threads started
        tuning.tune(cfg, 2, n=200, jobs=jobs)
    t1, t2, tc, loads = [], [], [], []
    agree = None
    for _ in range(runs):
        loads.append(_load())
        res2 = tuning.tune(cfg, 2, n=n, jobs=2)
        t2.append(res2.wall_time)
        if res2.extra.get("kernel_threads") != 2:
            raise SystemExit("tune(jobs=2) did not run on the kernel's threads")
        t1.append(tuning.tune(cfg, 2, n=n, jobs=1).wall_time)
        if exe is not None:
            _, s, costs = _run_c(exe, tmp / "c_thr.bin", [roots])
            tc.append(s)
            if agree is None:
                agree = _agree(costs, res2.cost, f"p = 2, n = {n}")
    out = {"n": n, "jobs2_s": _stats(t2), "jobs1_s": _stats(t1), "load_at_start": loads}
    out["jobs_scaling"] = out["jobs1_s"]["median"] / out["jobs2_s"]["median"]
    if exe is not None:
        out |= {"c_one_core_s": _stats(tc), "max_rel_diff": agree}
        out["ratio_jobs2_vs_c"] = out["jobs2_s"]["median"] / out["c_one_core_s"]["median"]
        out["ratio_jobs1_vs_c"] = out["jobs1_s"]["median"] / out["c_one_core_s"]["median"]
    return out


def bench_memory(sizes: list[int], runs: int, steps: int) -> dict:
    """(d) peak memory of the ``linterp tune`` command, costs-only, the table streamed to
    Parquet: one fresh process per run (bench_memory.one_run, parent and workers), the
    Table 1 scenario cut to ``steps`` samples so that the table is what is measured."""
    from bench_memory import one_run

    out = {}
    for n in sizes:
        rows, loads = [], []
        for _ in range(runs):
            loads.append(_load())
            rows.append(one_run(n, steps, 2, []))
        out[str(n)] = {
            "peak_mb": _stats([r["peak_rss_mb"] for r in rows]),
            "file_mb": rows[0]["file_mb"],
            "steps": steps,
            "wall_s": _stats([r["wall_s"] for r in rows]),
            "load_at_start": loads,
        }
    return out


def _fmt(s: dict, unit: str = "s") -> str:
    return f"{s['median']:.3f} {unit} ({s['min']:.3f}–{s['max']:.3f})"


def markdown(res: dict) -> str:
    """The table of numbers that goes into docs/performance-kernel.md."""
    lines = [f"Measured {res.get('date', '?')} on {res['machine']['cpus']} CPUs "
             f"({res['machine']['platform']}), {res['runs']} runs each: median (min–max).", ""]  # fmt: skip
    if not res.get("have_cc"):
        lines += ["**No `cc` on this machine: the C comparisons were skipped.**", ""]
    lines += ["| measurement | linterp | scalar C | ratio | target | load at start |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    a = res.get("whole")
    if a:
        lines.append(
            f"| (a) whole process, `linterp tune --p 0,1,2 --n 1000 --jobs 2` | {_fmt(a['linterp_s'])} "
            f"| {_fmt(a['c_process_s']) if 'c_process_s' in a else '–'} "
            f"| {a.get('ratio', float('nan')):.2f}× | ≤ 1.0× | {a['load_at_start']} |"
        )
    b = res.get("throughput")
    if b:
        lines.append(
            f"| (b) throughput p = 2, n = {b['n']:,}, costs-only, jobs 2 vs C on one core "
            f"| {_fmt(b['jobs2_s'])} | {_fmt(b['c_one_core_s']) if 'c_one_core_s' in b else '–'} "
            f"| {b.get('ratio_jobs2_vs_c', float('nan')):.2f}× | ≤ 0.6× | {b['load_at_start']} |"
        )
        lines.append(
            f"| (b') the same, jobs 1 vs C | {_fmt(b['jobs1_s'])} | | "
            f"{b.get('ratio_jobs1_vs_c', float('nan')):.2f}× | | |"
        )
        lines.append(
            f"| (c) jobs 1 / jobs 2 at n = {b['n']:,} | | | {b['jobs_scaling']:.2f}× | ≥ 1.8× | |"
        )
    d = res.get("memory")
    if d:
        for n, m in d.items():
            lines.append(
                f"| (d) peak RSS, `linterp tune --p 0 --n {int(n):,} --jobs 2`, costs-only, "
                f"{m['steps']} steps | {_fmt(m['peak_mb'], 'MB')}; Parquet file "
                f"{m['file_mb']:.1f} MB | | | flat in n | {m['load_at_start']} |"
            )
    if a:
        lines += ["", f"First run with an empty numba cache (compilation included): "
                  f"{a['cold_cache_first_run_s']:.1f} s."]  # fmt: skip
    if a and "max_rel_diff" in a:
        lines.append(f"C and linterp costs agree to {a['max_rel_diff']:.1e} relative (Table 1 workload)"
                     + (f" and {b['max_rel_diff']:.1e} (n = {b['n']:,})." if b and "max_rel_diff" in b else "."))  # fmt: skip
    return "\n".join(lines) + "\n"


def _update_doc(doc: Path, table: str) -> None:
    start, end = "<!-- bench_kernel:start -->", "<!-- bench_kernel:end -->"
    text = doc.read_text() if doc.exists() else f"{start}\n{end}\n"
    if start not in text:
        text += f"\n{start}\n{end}\n"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    doc.write_text(f"{head}{start}\n{table}{end}{tail}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", default="a,b,c,d", help="which of a, b, c, d (b and c run together)")
    ap.add_argument("--n-throughput", type=int, default=100_000)
    ap.add_argument("--n-memory", default="100000,1000000")
    ap.add_argument("--memory-runs", type=int, default=None, help="default: --runs")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "bench_kernel.json")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "performance-kernel.md")
    ap.add_argument("--memory-steps", type=int, default=20)
    args = ap.parse_args()
    only = set(args.only.replace(" ", "").split(","))
    import numba

    from linterp import tuning
    from linterp.plants import kernel
    from linterp.scenario.config import load_config

    if not kernel.available():
        raise SystemExit("the compiled kernel is not available (numba missing or disabled)")
    res = json.loads(args.out.read_text()) if args.out.exists() else {}
    res |= {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "runs": args.runs,
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "numba": numba.__version__,
            "kernel_exact": kernel.EXACT,
        },  # fmt: skip
        "load_at_start": _load(),
    }
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        exe = _compile_c(tmp)
        res["have_cc"] = exe is not None
        if exe is None:
            print("no cc on this machine: the C comparisons are skipped", file=sys.stderr)
        cfg = load_config(CONFIG)
        seed = cfg.get("tuning.seed")
        roots = [
            _write_roots(tmp / f"roots_p{p}.bin", p, tuning.draw(tuning.resolve_run(cfg, p, n=1000, seed=seed)))
            for p in (0, 1, 2)
        ]
        if "a" in only:
            res["whole"] = bench_whole(exe, tmp, roots, args.runs)
        if only & {"b", "c"}:
            res["throughput"] = bench_throughput(exe, tmp, args.n_throughput, args.runs)
        if "d" in only:
            sizes = [int(s) for s in args.n_memory.split(",")]
            res["memory"] = bench_memory(sizes, args.memory_runs or args.runs, args.memory_steps)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = args.out.with_suffix(".json.tmp")
    tmp_out.write_text(json.dumps(res, indent=2) + "\n")
    os.replace(tmp_out, args.out)
    table = markdown(res)
    args.doc.parent.mkdir(parents=True, exist_ok=True)
    _update_doc(args.doc, table)
    print(table)


if __name__ == "__main__":
    main()
