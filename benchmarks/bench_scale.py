"""Scale figures for `linterp tune`: simulations per second by backend.

Costs-only mode (record=False) on the Table 1 scenario (configs/table1.toml, 600 steps,
Pioneer dynamic model), p = 2, for each n in --n:

- loky with 1 and 2 local worker processes,
- a Dask LocalCluster of 2 single-thread worker processes on 127.0.0.1, reached through
  joblib's Dask backend exactly as ``linterp tune --backend dask --scheduler …`` does
  (connecting the client is part of the timed run; starting the cluster is not, it is
  reported separately, as is starting loky's worker pool, which is warmed up first),
- loky with 2 workers plus the part-file checkpoints the CLI writes.

A last run sends chunks of one 1-step simulation through each backend: its time per chunk
is the dispatch cost alone (the Dask figure includes connecting the client once).

Every backend uses the same chunk plan (the CLI default, ``default_chunk_size(n, 2)``) and
every result is checked to be bit-for-bit identical to the first one. The overhead of
the Dask path is (t_dask − t_loky2) / t_loky2, in wall time and in CPU time (this process
plus all its worker processes, via psutil, which distributed brings): on a shared machine
the CPU figure is the one that survives other jobs' load.

    PYTHONPATH=src python benchmarks/bench_scale.py --n 10000,100000 --out benchmarks/results/scaling/bench_scale.json

Wall-clock numbers depend on the machine and on whatever else runs on it: the figures in
docs/scaling.md come from a 2-core machine shared with other jobs; the load average is
recorded next to each measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from linterp.scenario.config import load_config
from linterp.tuning import tune
from linterp.tuning.backends import start_local_cluster
from linterp.io.checkpoints import CheckpointRequest
from linterp.tuning.plan import default_chunk_size

ROOT = Path(__file__).resolve().parents[1]


def _cpu_seconds() -> float:
    """User + system CPU time of this process and every live descendant (loky workers, the
    LocalCluster's nannies and workers): the work done, whatever share of the cores the
    machine gave us."""
    import psutil  # comes with distributed

    me = psutil.Process()
    total = 0.0
    for proc in [me, *me.children(recursive=True)]:
        try:
            t = proc.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += t.user + t.system
    return total


def _timed(label, fn, reference, repeat):
    best, res = float("inf"), None
    load = os.getloadavg()[0]
    cpu = 0.0
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), _cpu_seconds()
        res = fn()
        dt = time.perf_counter() - t0
        if dt < best:
            best, cpu = dt, _cpu_seconds() - c0
    if reference is not None:
        for name, col in reference.columns.items():
            assert col.tobytes() == res.columns[name].tobytes(), (label, name)
    # cores we actually got = CPU seconds / wall seconds (other jobs share the machine);
    # CPU seconds per 1000 sims is the cost of the work, nearly independent of that load
    print(
        f"  {label:<22} {best:8.2f} s  {res.n / best:8.0f} sims/s  "
        f"{1000 * cpu / res.n:6.2f} CPU-s/1000 sims  (got {cpu / best:.2f} cores, load {load:.1f})",
        flush=True,
    )
    return res, {
        "seconds": round(best, 3),
        "sims_per_s": round(res.n / best, 1),
        "cpu_s": round(cpu, 2),
        "cpu_s_per_1000": round(1000 * cpu / res.n, 3),
        "cores_used": round(cpu / best, 2),
        "load1": load,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", default="10000,100000", help="comma-separated n values")
    ap.add_argument("--p", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="best of this many runs")
    ap.add_argument("--config", default=str(ROOT / "configs" / "table1.toml"))
    ap.add_argument("--out", default=None, help="JSON file for the figures")
    ap.add_argument(
        "--overhead-chunks", type=int, default=100, help="chunks in the dispatch-cost run (0: skip)"
    )
    ap.add_argument(
        "--checkpoint-max-n", type=int, default=10_000, help="time checkpoints only up to this n"
    )
    args = ap.parse_args(argv)
    ns = [int(v) for v in args.n.split(",")]
    cfg = load_config(args.config, [])

    t0 = time.perf_counter()
    cluster = start_local_cluster(n_workers=2)
    startup = time.perf_counter() - t0
    print(f"Dask LocalCluster (2 workers, 127.0.0.1) started in {startup:.2f} s", flush=True)
    report = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "platform": platform.platform(),
        },
        "scenario": f"{args.config}, p={args.p}, costs-only",
        "dask_cluster_startup_s": round(startup, 2),
        "runs": {},
    }
    tiny = load_config(args.config, ["simulation.n_steps=1"])
    t0 = time.perf_counter()
    tune(tiny, args.p, n=2, seed=0, chunk_size=1, jobs=2)  # start loky's reusable pool
    report["loky_pool_startup_s"] = round(time.perf_counter() - t0, 2)
    print(f"loky pool (2 workers) started in {report['loky_pool_startup_s']:.2f} s", flush=True)
    try:
        for n in ns:
            chunk = default_chunk_size(n, 2)
            print(f"n = {n}, p = {args.p}, chunks of {chunk}", flush=True)
            kw = dict(n=n, seed=0, chunk_size=chunk)
            row = {"chunk_size": chunk}
            ref, row["loky_1"] = _timed(
                "1 worker (in-process)",
                lambda kw=kw: tune(cfg, args.p, jobs=1, **kw),
                None,
                args.repeat,
            )
            _, row["loky_2"] = _timed(
                "loky, 2 workers", lambda kw=kw: tune(cfg, args.p, jobs=2, **kw), ref, args.repeat
            )
            _, row["dask_2"] = _timed(
                "dask, 2 workers",
                lambda kw=kw: tune(
                    cfg, args.p, backend="dask", scheduler=cluster.scheduler_address, **kw
                ),
                ref,
                args.repeat,
            )

            def checkpointed(kw=kw):
                with tempfile.TemporaryDirectory() as d:
                    req = CheckpointRequest(Path(d) / "tune_li_lsq_p2", resume=False)
                    return tune(cfg, args.p, jobs=2, checkpoint=req, **kw)

            base = row["loky_2"]["seconds"]
            row["dask_overhead"] = round((row["dask_2"]["seconds"] - base) / base, 3)
            cbase = row["loky_2"]["cpu_s"]
            row["dask_cpu_overhead"] = round((row["dask_2"]["cpu_s"] - cbase) / cbase, 3)
            if n <= args.checkpoint_max_n:
                _, row["loky_2_checkpointed"] = _timed(
                    "loky, 2 + checkpoints", checkpointed, ref, args.repeat
                )
                row["checkpoint_overhead"] = round(
                    (row["loky_2_checkpointed"]["seconds"] - base) / base, 3
                )
            row["speedup_2_vs_1"] = round(row["loky_1"]["seconds"] / base, 2)
            ck = row.get("checkpoint_overhead")
            print(
                f"  dask vs loky(2): wall {100 * row['dask_overhead']:+.1f} %, "
                f"CPU {100 * row['dask_cpu_overhead']:+.1f} %   "
                + (f"checkpoints: {100 * ck:+.1f} %   " if ck is not None else "")
                + f"loky 2 vs 1 worker: x{row['speedup_2_vs_1']}",
                flush=True,
            )
            report["runs"][str(n)] = row
        if args.overhead_chunks:
            # Dispatch cost alone: chunks of one 1-step simulation, so almost all the time
            # is pickling the task, scheduling it and returning the result.
            k = args.overhead_chunks
            print(f"dispatch overhead: {k} chunks of one 1-step simulation", flush=True)
            over = {}
            for label, kw in [
                ("loky_2", dict(jobs=2)),
                ("threads_2", dict(jobs=2, backend="threads")),
                ("dask_2", dict(backend="dask", scheduler=cluster.scheduler_address)),
            ]:
                tune(tiny, args.p, n=k, seed=0, chunk_size=1, **kw)  # warm the pool
                t0 = time.perf_counter()
                tune(tiny, args.p, n=k, seed=0, chunk_size=1, **kw)
                dt = time.perf_counter() - t0
                over[label] = {"ms_per_chunk": round(1000 * dt / k, 2)}
                print(f"  {label:<10} {1000 * dt / k:7.2f} ms per chunk", flush=True)
            import distributed

            t0 = time.perf_counter()
            with distributed.Client(cluster.scheduler_address, timeout="10s"):
                pass
            over["dask_client_connect_s"] = round(time.perf_counter() - t0, 3)
            print(f"  dask client connect + close: {over['dask_client_connect_s']:.3f} s")
            report["dispatch_overhead"] = over
    finally:
        cluster.close()
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
