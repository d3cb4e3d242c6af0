"""Peak memory of a costs-only `linterp tune` run against n (docs/performance.md).

Each run is a fresh child process ``python -m linterp tune --p 0 --n N --quiet`` on the
Table 1 config shortened with ``--set simulation.n_steps=STEPS`` (the simulations are
cheap, so the table is what the memory measures). Its peak resident memory is the
``ru_maxrss`` that ``os.wait4`` returns for it: the largest resident set of the child and
of every descendant it reaped (loky workers included), so "parent + children". Each n is
run ``--repeat`` times, in a new temporary output directory each time; the table prints
the median, min and max, with the machine's load average at the start.

Usage: PYTHONPATH=src python benchmarks/bench_memory.py [--n 100000,1000000]
       [--steps 20] [--repeat 3] [--jobs 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def one_run(n: int, steps: int, jobs: int, extra: list[str]) -> dict:
    """Peak RSS (MB) and wall time (s) of one `linterp tune` child process."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "linterp", "tune", "--p", "0", "--n", str(n)]
        cmd += ["--jobs", str(jobs), "--quiet", "--out", out, "--config"]
        cmd += [str(ROOT / "configs" / "table1.toml"), "--set", f"simulation.n_steps={steps}"]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        stdout, stderr = proc.stdout.read().decode(), proc.stderr.read().decode()
        proc.stdout.close()
        proc.stderr.close()
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise SystemExit(f"run failed ({proc.returncode}): {' '.join(cmd)}\n{stderr}")
        size = sum(f.stat().st_size for f in Path(out).glob("*.parquet"))
    return {"peak_rss_mb": usage.ru_maxrss / 1024, "wall_s": wall, "file_mb": size / 1e6,
            "summary": stdout.strip().splitlines()[1:4]}  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", default="100000,1000000")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    rows = []
    for n in (int(v) for v in args.n.split(",")):
        runs = [one_run(n, args.steps, args.jobs, []) for _ in range(args.repeat)]
        rss = [r["peak_rss_mb"] for r in runs]
        wall = [r["wall_s"] for r in runs]
        rows.append({"n": n, "runs": runs, "rss_median": statistics.median(rss),
                     "rss_min": min(rss), "rss_max": max(rss),
                     "wall_median": statistics.median(wall)})  # fmt: skip
        r = rows[-1]
        print(
            f"n={n:>9}  peak RSS median {r['rss_median']:.1f} MB "
            f"(min {r['rss_min']:.1f}, max {r['rss_max']:.1f}, {args.repeat} runs)  "
            f"wall median {r['wall_median']:.1f} s  file {runs[0]['file_mb']:.1f} MB",
            flush=True,
        )
    print(f"load average at start: {load:.2f}")
    if args.json:
        args.json.write_text(json.dumps({"load": load, "steps": args.steps, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
