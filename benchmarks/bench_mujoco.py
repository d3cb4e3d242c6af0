"""Speed of the MuJoCo plant: the stepping loop against the batched rollout path.

Simulations per second of 60 s Table 1 episodes (configs/mujoco.toml: LI p = 1, random
roots, the compiled controller step) on --cores cores, three ways, interleaved within
each of --runs rounds so that a changing machine load hits every variant alike:

* ``loop``      the plant before the batched path (``plant.stepping = "loop"``, one
                ``MjData`` after another), the batch split over --cores worker
                processes as ``linterp tune --jobs`` splits it;
* ``rollout``   the reference model, the whole batch in one process, one
                ``mujoco.rollout`` call per sample on --cores threads;
* ``fast``      the same with the cheaper model (--fast-timestep, --fast-cone).

Also µs per MuJoCo step of each model (one ``MjData``, ``mj_step`` with ``nstep``, a
turning robot): the physics floor. Each measurement records the 1-minute load average
beside it; the medians over the rounds are reported. Writes --out (JSON) and prints a
markdown table. ``make bench-mujoco`` runs it (``MUJOCO_BENCH_BATCH`` sets the size).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CONFIG = "configs/mujoco.toml"


def _episode(plant_kw: dict, roots: np.ndarray, seconds: float) -> float:
    """Wall time of one batch of closed-loop episodes on a MuJoCo plant built from kw."""
    from linterp.core.controllers import LinearInterpolation
    from linterp.core.engine import simulate
    from linterp.native.loop import CompiledController
    from linterp.plants.mujoco import MujocoPioneer
    from linterp.scenario import Scenario
    from linterp.scenario.config import load_config

    scen = Scenario.from_config(load_config(CONFIG))
    plant = MujocoPioneer(**plant_kw)
    plant.initial_state(np.zeros((3, 1)))  # builds the model: not part of the episode
    ctrl = CompiledController(LinearInterpolation.from_roots(roots, scen.Ts))
    n = int(round(seconds / scen.Ts))
    t0 = time.perf_counter()
    res = simulate(ctrl, plant, scen.reference, scen.pose0, n, speeds0=scen.speeds0,
                   record=False, window=scen.window)  # fmt: skip
    wall = time.perf_counter() - t0
    if res.diverged.any():
        raise RuntimeError(f"{int(res.diverged.sum())} benchmark runs diverged: {plant_kw}")
    return wall


def _loop(pool, cores, roots, seconds) -> float:
    """The stepping loop, the batch split over the worker processes (wall of the slowest)."""
    t0 = time.perf_counter()
    parts = np.array_split(roots, cores)
    futs = [pool.submit(_episode, {"stepping": "loop"}, p, seconds) for p in parts if len(p)]
    for f in futs:
        f.result()
    return time.perf_counter() - t0


def step_cost(timestep: float, cone: str, seconds: float = 2.0) -> float:
    """µs per mj_step of one model (best of 3), a robot turning at the servo setpoints."""
    import mujoco

    from linterp.plants.mujoco_rollout import build_model

    m = build_model(1.0, 12.0, 0.111, 0.394, kv=3.5, ki=50.0, torque_limit=5.0,
                    armature=0.05, timestep=timestep, cone=cone)  # fmt: skip
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=200)
    d.ctrl[:] = (1.0, 1.0, 3.0, 3.0, 1.0, 1.0, 3.0, 3.0)
    n = int(round(seconds / timestep))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=n)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def _record(rows, variant, wall, batch, seconds):
    rows.append({"variant": variant, "wall_s": wall, "sims_per_s": batch / wall,
                 "episode_s": seconds, "batch": batch, "load1": os.getloadavg()[0]})  # fmt: skip
    print(f"  {variant:<8} {batch / wall:7.2f} sims/s  ({wall:.1f} s, load {rows[-1]['load1']:.1f})",
          flush=True)  # fmt: skip


def measure(a) -> dict:
    roots = np.random.default_rng(0).uniform(0.88, 0.99, (a.batch, 2))
    fast = {"timestep": a.fast_timestep, "cone": a.fast_cone, "nthread": a.cores}
    ref = {"nthread": a.cores}
    rows, steps = [], []
    with ProcessPoolExecutor(a.cores) as pool:
        warm = [pool.submit(_episode, {"stepping": "loop"}, roots[:1], 0.2) for _ in range(a.cores)]
        for f in warm:
            f.result()  # warm workers: imports and model built before the clock runs
        for r in range(a.runs):
            print(f"round {r + 1}/{a.runs}", flush=True)
            _record(rows, "loop", _loop(pool, a.cores, roots, a.seconds), a.batch, a.seconds)
            _record(rows, "rollout", _episode(ref, roots, a.seconds), a.batch, a.seconds)
            _record(rows, "fast", _episode(fast, roots, a.seconds), a.batch, a.seconds)
            steps.append({"reference_us": step_cost(0.002, "elliptic"),
                          "fast_us": step_cost(a.fast_timestep, a.fast_cone),
                          "load1": os.getloadavg()[0]})  # fmt: skip
    return {"rows": rows, "step_cost": steps, "fast": fast}


def summary(res: dict) -> dict:
    med = {}
    for v in ("loop", "rollout", "fast"):
        rs = [r for r in res["rows"] if r["variant"] == v]
        med[v] = {"sims_per_s": statistics.median(r["sims_per_s"] for r in rs),
                  "load1": [round(r["load1"], 2) for r in rs]}  # fmt: skip
    for k in ("reference_us", "fast_us"):
        med[k] = statistics.median(s[k] for s in res["step_cost"])
    med["rollout_over_loop"] = med["rollout"]["sims_per_s"] / med["loop"]["sims_per_s"]
    med["fast_over_loop"] = med["fast"]["sims_per_s"] / med["loop"]["sims_per_s"]
    return med


def table(med: dict, a) -> str:
    return "\n".join([
        f"| path | sims/s of {a.seconds:g} s episodes (median of {a.runs}) | × loop | load averages |",
        "|---|---|---|---|",
        f"| stepping loop, {a.cores} processes | {med['loop']['sims_per_s']:.2f} | 1 | {med['loop']['load1']} |",
        f"| rollout, reference model, {a.cores} threads | {med['rollout']['sims_per_s']:.2f} | "
        f"{med['rollout_over_loop']:.2f} | {med['rollout']['load1']} |",
        f"| rollout, fast model ({a.fast_timestep * 1e3:g} ms, {a.fast_cone}), {a.cores} threads | "
        f"{med['fast']['sims_per_s']:.2f} | {med['fast_over_loop']:.2f} | {med['fast']['load1']} |",
        "",
        f"µs per MuJoCo step (one core, median of {a.runs}): reference {med['reference_us']:.1f}, "
        f"fast {med['fast_us']:.1f}",
    ])  # fmt: skip


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=8, help="episodes per measurement")
    ap.add_argument("--runs", type=int, default=5, help="interleaved rounds (median)")
    ap.add_argument("--seconds", type=float, default=60.0, help="episode length, s")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--fast-timestep", type=float, default=0.005)
    ap.add_argument("--fast-cone", default="elliptic")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/mujoco.json"))
    a = ap.parse_args()
    import mujoco

    res = measure(a)
    med = summary(res)
    text = table(med, a)
    print(text)
    res.update(summary=med, args=vars(a) | {"out": str(a.out)}, table=text,
               versions={"mujoco": mujoco.__version__, "numpy": np.__version__,
                         "python": platform.python_version()},
               machine={"cpus": os.cpu_count(), "processor": platform.machine()})  # fmt: skip
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1) + "\n")
    tmp.replace(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
