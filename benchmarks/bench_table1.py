"""Benchmark of the Table 1 workload. Run by ``make bench``, never by the tests.

One run measures, on this machine:

1. ``linterp.tuning.tune`` for the Table 1 workload (configs/table1.toml: p = 0, 1, 2,
   1000 simulations each), in-process, per p and in total, with jobs 1 and jobs 2, for
   the Pioneer kernel backends "numba" (when installed) and "numpy". Each backend runs in
   its own child process (joblib's worker processes keep the environment they started
   with). Every timing is the best of ``--repeat`` runs after one warm-up run, because the
   machine is shared; the first (cold) run, which pays for starting the workers and loading
   numba, is reported beside it.
2. The scalar reference: benchmarks/scalar_loop.py (plain Python floats, one simulation
   at a time) on the first ``--scalar-runs`` draws of each p, scaled to 1000 per p.
3. Throughput for n = 100, 1 000, 10 000, 100 000 in costs-only mode (``simulate(...,
   record=False)``, one process, p = 2), one child process per n, with its peak resident
   memory (VmHWM) and the resident memory before the simulation.

Before any time is reported, the costs of the fast paths are checked against the scalar
loop (relative difference ≤ 1e-9 on every run both did) and against each other (jobs 1
vs jobs 2, numba vs numpy: identical bits); a mismatch aborts without writing results.
Writes benchmarks/results/bench.json (atomically) and prints a table.

Usage: PYTHONPATH=src python benchmarks/bench_table1.py [--repeat 3] [--scalar-runs 10]
       [--sizes 100,1000,10000,100000] [--numpy-max-n 10000] [--out benchmarks/results/bench.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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
N_TABLE1 = 1000
REL_TOL = 1e-9


def _child(args: list[str], env_extra: dict[str, str]) -> dict:
    env = dict(os.environ)
    env.update(env_extra)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    cmd = [sys.executable, str(Path(__file__).resolve()), *args]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        raise SystemExit(f"benchmark child failed: {' '.join(args)}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _rss_mb(field: str = "VmRSS") -> float:
    """Resident memory (VmRSS) or its peak (VmHWM) of this process, in MB.

    VmHWM rather than ru_maxrss: Linux carries ru_maxrss over an exec, so a child would
    report its parent's size.
    """
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _backend_in_use() -> str:
    if os.environ.get("LINTERP_NATIVE", "1") == "0":
        return "numpy"  # decided without importing numba (it would inflate peak RSS)
    from linterp.plants import pioneer

    return "numpy" if pioneer._numba_kernel() is None else "numba"


def _cpu_with_children() -> float:
    """CPU seconds of this process plus its live children (the joblib workers)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = time.process_time()
    me = os.getpid()
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me:  # ppid
            total += (int(fields[11]) + int(fields[12])) / tick  # utime + stime
    return total


# --------------------------------------------------------------------------- children
def child_tune(repeat: int) -> dict:
    """Section 1 in this process: tune p = 0, 1, 2 with jobs 1 and 2."""
    from linterp.scenario.config import load_config
    from linterp.tuning import tune

    cfg = load_config(CONFIG)
    out: dict = {"backend": _backend_in_use(), "jobs": {}}
    costs = {}
    for jobs in (1, 2):
        t0 = time.perf_counter()
        tune(cfg, 0, n=jobs * 10, jobs=jobs)  # warm-up: workers, numba load, caches
        cold = time.perf_counter() - t0
        per_p = {p: [] for p in PS}
        totals, cpus = [], []
        for _ in range(repeat):
            total = 0.0
            c0 = _cpu_with_children()
            for p in PS:
                res = tune(cfg, p, n=N_TABLE1, jobs=jobs)
                per_p[p].append(res.wall_time)
                total += res.wall_time
                costs.setdefault((jobs, p), res.cost)
                if not np.array_equal(costs[(jobs, p)], res.cost):
                    raise SystemExit("tune results differ between repeats")
            cpus.append(_cpu_with_children() - c0)
            totals.append(total)
        out["jobs"][jobs] = {
            "warmup_s": cold,
            "per_p_best_s": {p: min(v) for p, v in per_p.items()},
            "per_p_all_s": {p: v for p, v in per_p.items()},
            "total_best_s": min(totals),
            "total_all_s": totals,
            "cpu_s_all": cpus,  # CPU of parent + workers per repeat (all three p)
        }
    for p in PS:
        if not np.array_equal(costs[(1, p)], costs[(2, p)]):
            raise SystemExit(f"jobs 1 and jobs 2 give different costs for p={p}")
    out["costs"] = {p: costs[(1, p)].tolist() for p in PS}
    out["min_cost"] = {p: float(np.min(costs[(1, p)])) for p in PS}
    out["diverged"] = {p: int(np.sum(~np.isfinite(costs[(1, p)]))) for p in PS}
    return out


def child_scalar(runs: int) -> dict:
    """Section 2: the scalar loop on the first ``runs`` draws of each p."""
    sys.path.insert(0, str(HERE))
    from scalar_loop import simulate_one

    from linterp.core.gains import gains_from_roots
    from linterp.scenario import Scenario
    from linterp.scenario.config import load_config
    from linterp.tuning.sampling import draw_rows
    from linterp.tuning.spec import resolve_run

    cfg = load_config(CONFIG)
    sc = Scenario.from_config(cfg)
    plant = sc.plant
    if getattr(plant, "a", 0.0) != 0.0 or cfg.get("controller.v_law") != "lsq":
        raise SystemExit("the scalar loop implements a = 0 and the lsq law only")
    limits = (plant.u_max, plant.w_max, plant.du_max, plant.dw_max)
    xr, yr = sc.reference.x.tolist(), sc.reference.y.tolist()
    out = {"runs_per_p": runs, "costs": {}, "time_s": {}, "cpu_s": {}}
    for p in PS:
        roots = draw_rows(resolve_run(cfg, p, jobs=1), 0, runs)  # tuning's own first rows
        k, K = gains_from_roots(roots, sc.Ts)
        t0 = time.perf_counter()
        c0 = time.process_time()
        costs = [
            simulate_one(
                float(k[i]),
                [float(v) for v in K[i]],
                sc.Ts,
                xr,
                yr,
                sc.n_steps,
                tuple(float(v) for v in sc.pose0),
                tuple(float(v) for v in sc.speeds0),
                plant.theta,
                plant.substeps,
                limits,
                sc.divergence_distance,
            )["cost"]
            for i in range(runs)
        ]
        out["time_s"][p] = time.perf_counter() - t0
        out["cpu_s"][p] = time.process_time() - c0
        out["costs"][p] = costs
    return out


def child_throughput(n: int) -> dict:
    """Section 3 for one n: costs-only simulate of n runs (p = 2), time and memory."""
    from linterp.core.controllers import LinearInterpolation
    from linterp.core.gains import roots_from_uniform
    from linterp.scenario import Scenario
    from linterp.scenario.config import load_config

    cfg = load_config(CONFIG)
    sc = Scenario.from_config(cfg)
    rng = np.random.default_rng(0)
    roots = roots_from_uniform(rng, n, 2, 0.88, 0.99)
    ctrl = LinearInterpolation.from_roots(roots, sc.Ts)
    warm = LinearInterpolation.from_roots(roots[:2], sc.Ts)
    sc.run(warm, record=False)  # numba load / first-call costs outside the timing
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    res = sc.run(ctrl, record=False)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    peak = _rss_mb("VmHWM")
    return {
        "backend": _backend_in_use(),
        "n": n,
        "wall_s": wall,
        "cpu_s": cpu,
        "sims_per_s": n / wall,
        "steps_per_s": n * sc.n_steps / wall,
        "rss_before_mb": rss0,
        "peak_rss_mb": peak,
        "diverged": int(res.diverged.sum()),
    }


def _spin(n: int) -> float:
    t0 = time.process_time()
    s = 0
    for i in range(n):
        s += i
    return time.process_time() - t0


def parallel_probe(n: int = 10_000_000) -> dict:
    """How many cores this process really gets now: one pure-Python spin loop alone, then
    two at once on two joblib workers. On an idle 2-core machine both take the same wall
    time (effective cores ≈ 2); when other sessions keep a core busy the pair takes twice
    as long (≈ 1), and no ``--jobs 2`` speed-up can be measured."""
    from joblib import Parallel, delayed

    Parallel(n_jobs=2)(delayed(_spin)(10) for _ in range(2))  # start the workers
    t0 = time.perf_counter()
    _spin(n)
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    Parallel(n_jobs=2)(delayed(_spin)(n) for _ in range(2))
    two = time.perf_counter() - t0
    return {"one_loop_s": one, "two_loops_on_2_workers_s": two, "effective_cores": 2 * one / two}


# ----------------------------------------------------------------------------- parent
def machine_info() -> dict:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import numba

        numba_version = numba.__version__
    except ImportError:
        numba_version = None
    env_vars = {
        k: v
        for k, v in os.environ.items()
        if k.startswith(("OPENBLAS", "OMP_", "MKL_", "NUMBA_", "LINTERP_"))
    }
    return {
        "cpu_model": cpu,
        "cpu_count": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba_version,
        "platform": platform.platform(),
        "env": env_vars,
        "loadavg_start": os.getloadavg(),
    }


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".bench-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scalar-runs", type=int, default=10)
    ap.add_argument("--sizes", default="100,1000,10000,100000")
    ap.add_argument("--numpy-max-n", type=int, default=10000)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench.json"))
    ap.add_argument("--child", choices=("tune", "scalar", "throughput"))
    ap.add_argument("--n", type=int, default=0)
    a = ap.parse_args(argv)

    if a.child == "tune":
        print(json.dumps(child_tune(a.repeat)))
        return 0
    if a.child == "scalar":
        print(json.dumps(child_scalar(a.scalar_runs)))
        return 0
    if a.child == "throughput":
        print(json.dumps(child_throughput(a.n)))
        return 0

    info = machine_info()
    sizes = [int(s) for s in a.sizes.split(",")]
    have_numba = info["numba"] is not None
    backends = (["numba"] if have_numba else []) + ["numpy"]
    env_for = {"numba": {"LINTERP_NATIVE": "1"}, "numpy": {"LINTERP_NATIVE": "0"}}

    print(
        f"machine: {info['cpu_model']}, {info['cpus_usable']} cpus, numpy {info['numpy']}, "
        f"numba {info['numba']}, load {info['loadavg_start']}",
        flush=True,
    )
    probe_before = parallel_probe()
    print(f"parallel probe: effective cores {probe_before['effective_cores']:.2f}", flush=True)
    tune_res = {}
    for b in backends:
        print(f"[1] tune Table 1 workload, backend {b} ...", flush=True)
        tune_res[b] = _child(["--child", "tune", "--repeat", str(a.repeat)], env_for[b])
        if tune_res[b]["backend"] != b:
            raise SystemExit(f"backend {b} requested, {tune_res[b]['backend']} used")
    print("[2] scalar Python loop ...", flush=True)
    scalar = _child(["--child", "scalar", "--scalar-runs", str(a.scalar_runs)], {})
    thr = []
    for b in backends:
        for n in sizes:
            if b == "numpy" and n > a.numpy_max_n:
                continue
            print(f"[3] throughput n={n}, backend {b} ...", flush=True)
            thr.append(_child(["--child", "throughput", "--n", str(n)], env_for[b]))

    # ---- checks before any time is reported
    checks = {}
    ref_b = backends[0]
    for p in PS:
        fast = np.asarray(tune_res[ref_b]["costs"][str(p)])
        sc = np.asarray(scalar["costs"][str(p)])
        r = _rel(fast[: len(sc)], sc)
        checks[f"scalar_vs_fast_p{p}_max_rel"] = r
        if not r <= REL_TOL:
            raise SystemExit(f"p={p}: fast path and scalar loop differ by {r:.3g} relative")
        for b in backends[1:]:
            if tune_res[b]["costs"][str(p)] != tune_res[ref_b]["costs"][str(p)]:
                raise SystemExit(f"p={p}: backends {ref_b} and {b} give different costs")
    checks["backends_identical"] = True
    checks["jobs1_vs_jobs2_identical"] = True

    # ---- table
    scalar_per_1000 = {p: scalar["time_s"][str(p)] / scalar["runs_per_p"] * N_TABLE1 for p in PS}
    scalar_total = sum(scalar_per_1000.values())
    scalar_cpu_total = sum(scalar["cpu_s"][str(p)] / scalar["runs_per_p"] * N_TABLE1 for p in PS)
    rows = []
    print()
    print("Table 1 workload (3 x 1000 simulations, 600 steps, Pioneer RK4 x10), wall time,")
    print(
        f"best of {a.repeat} after a warm-up; machine shared, load at start {info['loadavg_start']}"
    )
    print(
        f"{'path':<26}{'p=0 s':>9}{'p=1 s':>9}{'p=2 s':>9}{'total s':>10}{'vs scalar':>11}"
        f"{'cpu s':>8}"
    )
    for b in backends:
        for jobs in ("1", "2"):
            j = tune_res[b]["jobs"][jobs]
            pp = j["per_p_best_s"]
            tot = j["total_best_s"]
            rows.append((f"tune {b} jobs {jobs}", pp, tot))
            print(
                f"{'tune ' + b + ' jobs ' + jobs:<26}{pp['0']:>9.3f}{pp['1']:>9.3f}{pp['2']:>9.3f}"
                f"{tot:>10.3f}{scalar_total / tot:>10.1f}x{min(j['cpu_s_all']):>8.2f}"
            )
    print(
        f"{'scalar Python (scaled)':<26}{scalar_per_1000[0]:>9.2f}{scalar_per_1000[1]:>9.2f}"
        f"{scalar_per_1000[2]:>9.2f}{scalar_total:>10.2f}{1.0:>10.1f}x"
    )
    ratios = ", ".join(
        f"{b} jobs {j} {scalar_cpu_total / min(tune_res[b]['jobs'][j]['cpu_s_all']):.1f}x"
        for b in backends
        for j in ("1", "2")
    )
    print(f"  scalar loop CPU {scalar_cpu_total:.2f} s (scaled); CPU ratio scalar / tune: {ratios}")
    print(
        f"  (scalar loop timed on {scalar['runs_per_p']} runs per p, scaled to 1000; "
        "cpu s = CPU seconds of the parent and its joblib workers, least of the repeats)"
    )
    for b in backends:
        t1 = tune_res[b]["jobs"]["1"]["total_best_s"]
        t2 = tune_res[b]["jobs"]["2"]["total_best_s"]
        print(
            f"  {b}: jobs 2 is {t1 / t2:.2f}x jobs 1; cold first call jobs 1 "
            f"{tune_res[b]['jobs']['1']['warmup_s']:.2f} s, jobs 2 {tune_res[b]['jobs']['2']['warmup_s']:.2f} s"
        )
    print()
    print("Costs-only throughput, one process, p = 2")
    print(
        f"{'backend':<8}{'n':>8}{'wall s':>9}{'cpu s':>9}{'sims/s':>10}{'steps/s':>12}"
        f"{'RSS before MB':>15}{'peak RSS MB':>13}"
    )
    for t in thr:
        print(
            f"{t['backend']:<8}{t['n']:>8}{t['wall_s']:>9.2f}{t['cpu_s']:>9.2f}"
            f"{t['sims_per_s']:>10.0f}{t['steps_per_s']:>12.3g}{t['rss_before_mb']:>15.0f}"
            f"{t['peak_rss_mb']:>13.0f}"
        )
    print()
    print(
        "checks: scalar vs fast max rel "
        + ", ".join(f"p{p} {checks[f'scalar_vs_fast_p{p}_max_rel']:.1e}" for p in PS)
        + "; backends and jobs 1/2 bit-identical"
    )

    info["loadavg_end"] = os.getloadavg()
    probe_after = parallel_probe()
    info["parallel_probe"] = {"before": probe_before, "after": probe_after}
    print(
        f"parallel probe (2 spin loops on 2 workers vs 1 alone): effective cores "
        f"{probe_before['effective_cores']:.2f} before, {probe_after['effective_cores']:.2f} after"
    )
    for b in backends:
        tune_res[b].pop("costs")
    data = {
        "machine": info,
        "checks": checks,
        "tune": tune_res,
        "scalar": {
            "runs_per_p": scalar["runs_per_p"],
            "time_s": scalar["time_s"],
            "per_1000_s": scalar_per_1000,
            "table1_total_s": scalar_total,
            "cpu_s": scalar["cpu_s"],
            "table1_total_cpu_s": scalar_cpu_total,
        },
        "throughput": thr,
        "settings": {"repeat": a.repeat, "sizes": sizes, "numpy_max_n": a.numpy_max_n},
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    _write_json(Path(a.out), data)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
