"""``make bench``: the compiled closed loop against the scalar C program and the numpy path.

Run by ``make bench``, never by the tests. It compiles benchmarks/table1_scalar.c with
``cc -O3``, writes the root sets linterp draws for the Table 1 workload (the same
``tuning.draw`` draws as ``linterp tune``) to files the C program reads, and measures,
each as the median of ``--runs`` runs (min–max beside it), the two sides of every ratio
interleaved in one run so that both see the same machine load:

a. whole process: ``linterp tune --p all --n 1000 --jobs 2 --out TMP --quiet``
   (start-up, imports, the three Parquet files: everything) against the whole C process;
b. p = 2, n = 1e5, costs-only: ``tuning.tune(..., jobs=2)`` in a warm process (two
   threads of the compiled loop) against the C program on one core for the same draws;
   beside it ``jobs=1`` in ``--jobs1-runs`` rounds (the compiled loop's speed per core);
c. robust tuning, ``linterp robust --p 0,1,2 --scenario-set robust-v1 --n 1000
   --n-scenarios 32 --objective cvar:0.9 --jobs 2`` as a whole process, the compiled path
   against the numpy path (``LINTERP_NATIVE=0``). The numpy side is slow, so by default
   it runs ``--robust-numpy-runs`` times at n = 1000 and, for the median of ``--runs``,
   at the smaller ``--robust-small-n`` with the compiled side at the same n beside it
   (no scaling: each ratio compares two measured runs of the same size);
d. ``linterp --help``, whole process, beside ``python -c pass``;
e. the scalar Python loop (benchmarks/scalar_loop.py, one simulation at a time in plain
   floats) on the first ``--scalar-runs`` draws of each p, scaled to 1000 per p, against
   the warm in-process ``tuning.tune`` of the Table 1 workload with ``jobs=2``.

Checked before any time is reported (a failure aborts without writing anything): the C
costs equal linterp's within 1e-9 relative on every run, and both find the same runs
diverged (the compiled loop agrees with the numpy engine to round-off, not bit for bit;
the C program differs from both in rounding order and in omitting a = 0 terms, so 1e-9
leaves room for that while catching any change of computation); the scalar Python loop
agrees with linterp to 1e-9 relative; in (c) the compiled and numpy tables agree on the
candidates and scenarios and their reach costs to the tolerance stated in the report.
The 1-minute load average is recorded at the start of every measurement.

Writes benchmarks/results/bench.json (atomically) and the table between the
``<!-- bench:start -->`` and ``<!-- bench:end -->`` markers of docs/performance.md.

Usage: PYTHONPATH=src python benchmarks/bench.py [--runs 5] [--only a,b,c,d,e]
       [--n-throughput 100000] [--jobs1-runs 1] [--robust-n 1000] [--robust-small-n 100]
       [--robust-numpy-runs 1] [--out benchmarks/results/bench.json] [--doc docs/performance.md]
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
PS = (0, 1, 2)
REL_TOL = 1e-9
# the robust tables of the two engines: the reach cost starts when the robot first comes
# within reach_distance of the reference, and a run whose integrators wind up against the
# Pioneer's limits amplifies round-off (tests/native/test_loop_equivalence.py); so the
# check is on the share of cells within 1e-9, and that the statuses agree
ROBUST_REL = 1e-9
ROBUST_MIN_SHARE = 0.99


# ----------------------------------------------------------------------------- helpers
def _env(**extra: str) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env.update(extra)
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


def _timed(cmd: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env or _env(), cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{res.stderr.strip()}")
    return wall


def _write_roots(path: Path, p: int, draws: np.ndarray) -> Path:
    with path.open("wb") as f:
        f.write(np.array([p, draws.shape[0]], dtype=np.int32).tobytes())
        f.write(np.ascontiguousarray(draws, dtype=float).tobytes())
    return path


def _compile_c(tmp: Path) -> tuple[Path | None, str | None]:
    cc = shutil.which("cc")
    if cc is None:
        return None, None
    exe = tmp / "table1_scalar"
    subprocess.run([cc, "-O3", "-o", str(exe), str(HERE / "table1_scalar.c"), "-lm"], check=True)
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    return exe, version.splitlines()[0] if version else cc


def _run_c(exe: Path, out: Path, roots: list[Path]) -> tuple[float, float, np.ndarray]:
    """(whole-process wall time, the program's own simulation time, costs)."""
    t0 = time.perf_counter()
    res = subprocess.run([str(exe), str(out), *map(str, roots)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"C reference failed: {res.stderr.strip()}")
    return wall, float(res.stdout.strip()), np.fromfile(out)


def _agree(other: np.ndarray, ours: np.ndarray, what: str, tol: float = REL_TOL) -> float:
    """Max relative difference; aborts unless ≤ tol and the same runs are finite."""
    fin_o, fin = np.isfinite(other), np.isfinite(ours)
    if other.shape != ours.shape or not np.array_equal(fin_o, fin):
        raise SystemExit(f"{what}: linterp and the reference disagree on which runs diverged")
    if not fin.any():
        return 0.0
    rel = float(np.max(np.abs(other[fin] - ours[fin]) / np.abs(ours[fin])))
    if rel > tol:
        raise SystemExit(f"{what}: costs differ by {rel:.3g} relative (> {tol})")
    return rel


def _tune_costs(out: Path) -> np.ndarray:
    import pyarrow.parquet as pq

    cols = [pq.read_table(out / f"tune_li_lsq_p{p}.parquet", columns=["cost"]) for p in PS]
    return np.concatenate([c["cost"].to_numpy() for c in cols])


# --------------------------------------------------------------------------- (a) whole
def tune_cmd(out: Path) -> list[str]:
    return [sys.executable, "-m", "linterp", "tune", "--p", "all", "--n", "1000", "--jobs", "2",
            "--out", str(out), "--quiet"]  # fmt: skip


def bench_whole(exe, tmp: Path, roots: list[Path], runs: int) -> dict:
    """(a) the whole ``linterp tune`` process against the whole C process, interleaved."""
    ours, c_wall, c_sim, loads = [], [], [], []
    agree = None
    for r in range(runs):
        loads.append(_load())
        out = tmp / f"whole{r}"
        ours.append(_timed(tune_cmd(out)))
        if exe is not None:
            w, s, costs = _run_c(exe, tmp / "c_whole.bin", roots)
            c_wall.append(w)
            c_sim.append(s)
            if agree is None:
                agree = _agree(costs, _tune_costs(out), "Table 1 workload, C vs linterp tune")
        shutil.rmtree(out)
    res = {"linterp_s": _stats(ours), "load_at_start": loads}
    if exe is not None:
        res |= {"c_process_s": _stats(c_wall), "c_simulation_s": _stats(c_sim),
                "max_rel_diff": agree}  # fmt: skip
        res["ratio"] = res["linterp_s"]["median"] / res["c_process_s"]["median"]
    return res


def bench_whole_breakdown(runs: int) -> dict:
    """Where the whole process's time goes: the same command's pieces, each a process."""
    steps = {
        "python -c pass": [sys.executable, "-c", "pass"],
        "import numpy": [sys.executable, "-c", "import numpy"],
        "import linterp.cli": [sys.executable, "-c", "import linterp.cli"],
        "import the tune command's modules": [sys.executable, "-c",
            "import linterp.cli, linterp.api, linterp.tuning, linterp.native.loop, pyarrow.parquet"],
        "linterp tune --help": [sys.executable, "-m", "linterp", "tune", "--help"],
    }  # fmt: skip
    out = {}
    for name, cmd in steps.items():
        loads = [_load()]
        out[name] = _stats([_timed(cmd) for _ in range(runs)]) | {"load_at_start": loads}
    return out


# ---------------------------------------------------------------------- (b) throughput
def bench_throughput(exe, tmp: Path, n: int, runs: int, jobs1_runs: int) -> dict:
    """(b) jobs 2 in a warm process against C on one core; jobs 1 beside it, in the
    first ``jobs1_runs`` rounds (it only shows the speed per core)."""
    from linterp import tuning
    from linterp.scenario.config import load_config

    cfg = load_config(CONFIG)
    spec = tuning.resolve_run(cfg, 2, n=n, seed=cfg.get("tuning.seed"))
    roots = _write_roots(tmp / "roots_thr.bin", 2, tuning.draw(spec))
    for jobs in (1, 2):  # warm: modules loaded, threads started
        tuning.tune(cfg, 2, n=200, jobs=jobs)
    t1, t2, tc, loads = [], [], [], []
    agree = None
    for r in range(runs):
        loads.append(_load())
        res2 = tuning.tune(cfg, 2, n=n, jobs=2)
        t2.append(res2.wall_time)
        if res2.extra.get("kernel_threads") != 2:
            raise SystemExit("tune(jobs=2) did not run on two threads of the compiled loop")
        if exe is not None:
            _, s, costs = _run_c(exe, tmp / "c_thr.bin", [roots])
            tc.append(s)
            if agree is None:
                agree = _agree(costs, res2.cost, f"p = 2, n = {n}, C vs tuning.tune")
        if r < jobs1_runs:
            t1.append(tuning.tune(cfg, 2, n=n, jobs=1).wall_time)
    out = {"n": n, "jobs2_s": _stats(t2), "jobs1_s": _stats(t1), "load_at_start": loads}
    out["jobs_scaling"] = out["jobs1_s"]["median"] / out["jobs2_s"]["median"]
    if exe is not None:
        out |= {"c_one_core_s": _stats(tc), "max_rel_diff": agree}
        out["ratio_jobs2_vs_c"] = out["jobs2_s"]["median"] / out["c_one_core_s"]["median"]
        out["ratio_jobs1_vs_c"] = out["jobs1_s"]["median"] / out["c_one_core_s"]["median"]
    return out


# -------------------------------------------------------------------------- (c) robust
def robust_cmd(out: Path, n: int) -> list[str]:
    return [sys.executable, "-m", "linterp", "robust", "--p", "0,1,2", "--scenario-set",
            "robust-v1", "--n", str(n), "--n-scenarios", "32", "--objective", "cvar:0.9",
            "--jobs", "2", "--out", str(out), "--quiet"]  # fmt: skip


def _robust_once(tmp: Path, n: int, native: bool, tag: str) -> tuple[float, Path]:
    out = tmp / f"robust_{tag}_{'c' if native else 'np'}_{n}"
    shutil.rmtree(out, ignore_errors=True)
    return _timed(robust_cmd(out, n), _env(LINTERP_NATIVE="1" if native else "0")), out


def _robust_matrix(out: Path, p: int):
    import pyarrow.parquet as pq

    t = pq.read_table(out / f"tune_robust-v1_li_p{p}_matrix.parquet")
    return {c: t[c].to_numpy(zero_copy_only=False) for c in ("sim", "scenario", "cost_reach",
                                                              "status")}  # fmt: skip


def robust_agreement(compiled: Path, numpy_out: Path) -> dict:
    """How closely the compiled and the numpy tables agree; aborts on a real difference."""
    worst, within, cells = 0.0, 0, 0
    for p in PS:
        a, b = _robust_matrix(compiled, p), _robust_matrix(numpy_out, p)
        for c in ("sim", "scenario", "status"):
            if not np.array_equal(a[c], b[c]):
                raise SystemExit(f"robust p={p}: the two engines differ in column {c}")
        x, y = a["cost_reach"], b["cost_reach"]
        fin = np.isfinite(y)
        if not np.array_equal(np.isfinite(x), fin):
            raise SystemExit(f"robust p={p}: the two engines differ on which costs are finite")
        rel = np.abs(x[fin] - y[fin]) / np.maximum(np.abs(y[fin]), 1e-300)
        worst = max(worst, float(rel.max(initial=0.0)))
        within += int((rel <= ROBUST_REL).sum()) + int((~fin).sum())
        cells += x.size
    share = within / cells
    if share < ROBUST_MIN_SHARE:
        raise SystemExit(f"robust: only {share:.4f} of the cells agree within {ROBUST_REL}")
    return {"cells": cells, "share_within_1e-9": share, "max_rel_diff": worst}


def bench_robust(tmp: Path, n: int, small_n: int, runs: int, numpy_runs: int) -> dict:
    """(c) the compiled against the numpy path: at n every run of the compiled side and
    ``numpy_runs`` of the numpy side; at ``small_n`` ``runs`` pairs, interleaved."""
    full_c, full_np, loads_full = [], [], []
    for r in range(max(runs, numpy_runs)):
        loads_full.append(_load())
        t, out_c = _robust_once(tmp, n, True, "full")
        full_c.append(t)
        if r < numpy_runs:
            t, out_np = _robust_once(tmp, n, False, "full")
            full_np.append(t)
    check = robust_agreement(out_c, out_np)
    small_c, small_np, loads_small = [], [], []
    for _ in range(runs if small_n else 0):
        loads_small.append(_load())
        small_c.append(_robust_once(tmp, small_n, True, "small")[0])
        small_np.append(_robust_once(tmp, small_n, False, "small")[0])
    res = {"n": n, "n_scenarios": 32, "compiled_s": _stats(full_c), "numpy_s": _stats(full_np),
           "load_at_start": loads_full, "agreement": check}  # fmt: skip
    res["speedup"] = res["numpy_s"]["median"] / res["compiled_s"]["median"]
    if small_n:
        res["small"] = {"n": small_n, "compiled_s": _stats(small_c), "numpy_s": _stats(small_np),
                        "load_at_start": loads_small}  # fmt: skip
        res["small"]["speedup"] = statistics.median(
            [a / b for a, b in zip(small_np, small_c, strict=True)]
        )
    return res


# ---------------------------------------------------------------------------- (d) help
def bench_help(runs: int) -> dict:
    """(d) ``linterp --help`` against the bare interpreter, interleaved, 2·runs each."""
    helps, bare, loads = [], [], []
    for _ in range(2 * runs):
        loads.append(_load())
        helps.append(_timed([sys.executable, "-m", "linterp", "--help"]))
        bare.append(_timed([sys.executable, "-c", "pass"]))
    return {"help_s": _stats(helps), "python_pass_s": _stats(bare), "load_at_start": loads}


# -------------------------------------------------------------------------- (e) scalar
def bench_scalar(scalar_runs: int, runs: int) -> dict:
    """(e) the scalar Python loop, scaled to 1000 per p, against warm ``tune`` jobs 2."""
    sys.path.insert(0, str(HERE))
    from scalar_loop import simulate_one

    from linterp import tuning
    from linterp.core.gains import gains_from_roots
    from linterp.scenario import Scenario
    from linterp.scenario.config import load_config

    cfg = load_config(CONFIG)
    sc = Scenario.from_config(cfg)
    plant = sc.plant
    if getattr(plant, "a", 0.0) != 0.0 or cfg.get("controller.v_law") != "lsq":
        raise SystemExit("the scalar loop implements a = 0 and the lsq law only")
    limits = (plant.u_max, plant.w_max, plant.du_max, plant.dw_max)
    xr, yr = sc.reference.x.tolist(), sc.reference.y.tolist()
    args = (sc.Ts, xr, yr, sc.n_steps, tuple(map(float, sc.pose0)), tuple(map(float, sc.speeds0)),
            plant.theta, plant.substeps, limits, sc.divergence_distance)  # fmt: skip
    loads, scalar_t, tune_t, worst = [_load()], 0.0, [], 0.0
    for p in PS:
        spec = tuning.resolve_run(cfg, p, n=1000, seed=cfg.get("tuning.seed"))
        k, K = gains_from_roots(tuning.draw(spec)[:scalar_runs], sc.Ts)
        t0 = time.perf_counter()
        costs = [simulate_one(float(k[i]), [float(v) for v in K[i]], *args)["cost"]
                 for i in range(scalar_runs)]  # fmt: skip
        scalar_t += (time.perf_counter() - t0) / scalar_runs * 1000
        ours = tuning.tune(cfg, p, n=1000, jobs=2).cost[:scalar_runs]
        worst = max(worst, _agree(np.asarray(costs), ours, f"p = {p}, scalar Python loop"))
    for _ in range(runs):
        loads.append(_load())
        tune_t.append(sum(tuning.tune(cfg, p, n=1000, jobs=2).wall_time for p in PS))
    res = {"scalar_runs_per_p": scalar_runs, "scalar_scaled_s": scalar_t,
           "tune_jobs2_s": _stats(tune_t), "max_rel_diff": worst, "load_at_start": loads}  # fmt: skip
    res["speedup"] = scalar_t / res["tune_jobs2_s"]["median"]
    return res


# ----------------------------------------------------------------------------- report
def _fmt(s: dict) -> str:
    return f"{s['median']:.3f} s ({s['min']:.3f}–{s['max']:.3f})"


def _loads(loads: list[float]) -> str:
    return f"{min(loads):.2f}–{max(loads):.2f}"


def _met(ok: bool) -> str:
    return "met" if ok else "**not met**"


def _rows(res: dict) -> list[str]:
    rows = []
    a, b, c, d = (res.get(k) for k in ("whole", "throughput", "robust", "help"))
    if a and "ratio" in a:
        rows.append(f"| (a) whole process `linterp tune --p all --n 1000 --jobs 2` against the "
                    f"C program's process | {_fmt(a['linterp_s'])} | {_fmt(a['c_process_s'])} "
                    f"| {a['ratio']:.2f}× | ≤ 1.0× (moonshot 0.6×) | {_met(a['ratio'] <= 1.0)} "
                    f"| {_loads(a['load_at_start'])} |")  # fmt: skip
    if b and "ratio_jobs2_vs_c" in b:
        rows.append(f"| (b) p = 2, n = {b['n']:,}, costs-only, 2 threads (warm `tuning.tune`) "
                    f"against C on one core | {_fmt(b['jobs2_s'])} | {_fmt(b['c_one_core_s'])} "
                    f"| {b['ratio_jobs2_vs_c']:.2f}× | ≤ 0.55× | "
                    f"{_met(b['ratio_jobs2_vs_c'] <= 0.55)} | {_loads(b['load_at_start'])} |")  # fmt: skip
        rows.append(f"| (b′) the same, 1 thread ({len(b['jobs1_s']['runs'])} run(s)) "
                    f"| {_fmt(b['jobs1_s'])} | | "
                    f"{b['ratio_jobs1_vs_c']:.2f}× | | | |")  # fmt: skip
    if c:
        rows.append(f"| (c) robust tune, n = {c['n']} × S = 32 per p, p = 0, 1, 2, whole "
                    f"process, numpy path against the compiled path | {_fmt(c['compiled_s'])} "
                    f"| {_fmt(c['numpy_s'])} ({len(c['numpy_s']['runs'])} run(s)) "
                    f"| {c['speedup']:.1f}× faster | ≥ 4× faster | {_met(c['speedup'] >= 4)} "
                    f"| {_loads(c['load_at_start'])} |")  # fmt: skip
        if "small" in c:
            s = c["small"]
            rows.append(f"| (c′) the same at n = {s['n']} × S = 32, pairs interleaved "
                        f"| {_fmt(s['compiled_s'])} | {_fmt(s['numpy_s'])} "
                        f"| {s['speedup']:.1f}× faster | | | {_loads(s['load_at_start'])} |")  # fmt: skip
    if d:
        rows.append(f"| (d) `linterp --help` (`python -c pass` in the reference column) "
                    f"| {_fmt(d['help_s'])} | {_fmt(d['python_pass_s'])} | | ≤ 0.3 s "
                    f"| {_met(d['help_s']['median'] <= 0.3)} | {_loads(d['load_at_start'])} |")  # fmt: skip
    return rows


def markdown(res: dict) -> str:
    """The table of numbers that goes into docs/performance.md."""
    m = res["machine"]
    lines = [f"Measured {res['date']} on {m['cpu_model']} ({m['cpus']} CPUs, "
             f"{m['platform']}, Python {m['python']}, numpy {m['numpy']}, {m['cc'] or 'no cc'}); "
             f"{res['runs']} runs each: median (min–max). Load average at the start of the "
             f"benchmark {res['load_at_start']:.2f}.", ""]  # fmt: skip
    if not res.get("have_cc"):
        lines += ["**No `cc` on this machine: the C comparisons were skipped.**", ""]
    lines += ["| measure | linterp | reference | ratio | target | | load |",
              "|---|---|---|---|---|---|---|", *_rows(res)]  # fmt: skip
    if res.get("breakdown"):
        lines += ["", "Pieces of the whole process (each a fresh process, median):", ""]
        lines += ["| command | wall |", "|---|---|"]
        lines += [f"| `{k}` | {_fmt(v)} |" for k, v in res["breakdown"].items()]
    e = res.get("scalar")
    if e:
        lines += ["", f"Second baseline: the scalar Python loop (benchmarks/scalar_loop.py), "
                  f"{e['scalar_runs_per_p']} runs per p scaled to 3 × 1000, "
                  f"{e['scalar_scaled_s']:.1f} s; warm `tuning.tune` of the same 3 × 1000 runs "
                  f"with 2 threads {_fmt(e['tune_jobs2_s'])}: {e['speedup']:.0f}× faster."]  # fmt: skip
    lines += ["", _checks_line(res)]
    return "\n".join(lines) + "\n"


def _checks_line(res: dict) -> str:
    a, b, c, e = (res.get(k) for k in ("whole", "throughput", "robust", "scalar"))
    parts = []
    if a and "max_rel_diff" in a:
        parts.append(f"C and `linterp tune` costs agree to {a['max_rel_diff']:.1e} relative "
                     "(Table 1 workload)")  # fmt: skip
    if b and "max_rel_diff" in b:
        parts.append(f"C and `tuning.tune` to {b['max_rel_diff']:.1e} (n = {b['n']:,})")
    if e:
        parts.append(f"the scalar Python loop and linterp to {e['max_rel_diff']:.1e}")
    if c:
        g = c["agreement"]
        parts.append(f"in (c) the compiled and numpy tables have the same candidates, "
                     f"scenarios and statuses, and {100 * g['share_within_1e-9']:.2f} % of "
                     f"the {g['cells']:,} reach costs agree within 1e-9 relative (worst "
                     f"{g['max_rel_diff']:.1e})")  # fmt: skip
    return ("Checked before any time was reported: " + "; ".join(parts) + ".") if parts else ""


def _update_doc(doc: Path, table: str) -> None:
    start, end = "<!-- bench:start -->", "<!-- bench:end -->"
    text = doc.read_text() if doc.exists() else f"{start}\n{end}\n"
    if start not in text:
        text += f"\n{start}\n{end}\n"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    doc.write_text(f"{head}{start}\n{table}{end}{tail}")


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".bench-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def machine_info(cc: str | None) -> dict:
    from linterp import native

    cpu = platform.processor()
    with open("/proc/cpuinfo") as f:
        cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    return {
        "cpu_model": cpu,
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cc": cc,
        # the file name only: no machine paths in the committed results
        "extension": Path(getattr(native.extension(), "__file__", "")).name or None,
        "env": {k: v for k, v in os.environ.items() if k.startswith(("OMP_", "LINTERP_"))},
    }


def _measure(only: set, args, tmp: Path, exe) -> dict:
    from linterp import tuning
    from linterp.scenario.config import load_config

    cfg = load_config(CONFIG)
    res = {}
    roots = [_write_roots(tmp / f"roots_p{p}.bin", p, tuning.draw(
        tuning.resolve_run(cfg, p, n=1000, seed=cfg.get("tuning.seed")))) for p in PS]  # fmt: skip
    steps = [("a", "whole", lambda: bench_whole(exe, tmp, roots, args.runs)),
             ("a", "breakdown", lambda: bench_whole_breakdown(args.runs)),
             ("b", "throughput", lambda: bench_throughput(exe, tmp, args.n_throughput, args.runs,
                                                      args.jobs1_runs)),
             ("c", "robust", lambda: bench_robust(tmp, args.robust_n, args.robust_small_n,
                                                  args.runs, args.robust_numpy_runs)),
             ("d", "help", lambda: bench_help(args.runs)),
             ("e", "scalar", lambda: bench_scalar(args.scalar_runs, args.runs))]  # fmt: skip
    for key, name, fn in steps:
        if key in only:
            print(f"[{key}] {name} (load {_load()}) ...", file=sys.stderr, flush=True)
            res[name] = fn()
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", default="a,b,c,d,e", help="which of a, b, c, d, e")
    ap.add_argument("--n-throughput", type=int, default=100_000)
    ap.add_argument("--jobs1-runs", type=int, default=1, help="(b′) rounds with jobs 1")
    ap.add_argument("--robust-n", type=int, default=1000)
    ap.add_argument("--robust-small-n", type=int, default=100, help="0: skip (c′)")
    ap.add_argument("--robust-numpy-runs", type=int, default=1)
    ap.add_argument("--scalar-runs", type=int, default=10)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench.json")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "performance.md")
    args = ap.parse_args()
    from linterp import native

    if not native.available():
        raise SystemExit(f"the compiled closed loop is not available: {native.why_unavailable()}")
    only = set(args.only.replace(" ", "").split(","))
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        exe, cc = _compile_c(tmp)
        res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "runs": args.runs,
               "machine": machine_info(cc), "load_at_start": _load(), "have_cc": exe is not None}  # fmt: skip
        if exe is None:
            print("no cc on this machine: the C comparisons are skipped", file=sys.stderr)
        res |= _measure(only, args, tmp, exe)
    res["load_at_end"] = _load()
    _write_json(args.out, res)
    table = markdown(res)
    if args.doc.exists() or args.doc.parent.is_dir():
        _update_doc(args.doc, table)
    print(table)


if __name__ == "__main__":
    main()
