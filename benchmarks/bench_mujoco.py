"""Speed of the MuJoCo plant: the stepping loop against the batched rollout path.

Simulations per second of 60 s Table 1 episodes (configs/mujoco.toml: LI p = 1, random
roots, the compiled controller step) on --cores cores, three ways, interleaved within
each of --runs rounds so that a changing machine load hits every variant alike:

* ``loop``      the plant before the batched path (``plant.stepping = "loop"``, one
                ``MjData`` after another), the batch split over --cores worker
                processes as ``linterp tune --jobs`` splits it;
* ``rollout``   the reference model, the whole batch in one process, one
                ``mujoco.rollout`` call per sample on --cores threads;
* ``fast …``    the same with each cheaper model of --fast (MuJoCo step and cone, with
                the model's own calibrated effective track: docs/mujoco.md).

Beside it, the seconds the episode spent inside ``mj_step`` (MuJoCo's own step timer,
wall time within the call, summed over the threads or members; other load inflates it):
what no change to the code around the physics can remove, so on a quiet machine --cores
divided by it bounds the rate of that model. Also µs per MuJoCo step
of each model (one ``MjData``, ``mj_step`` with ``nstep``, a
turning robot): the physics floor. Each measurement records the 1-minute load average
beside it, and the CPU time of the threads that simulated (a load-independent measure:
--cores divided by the CPU seconds per simulation is the rate on free cores, if the
work scales); the medians over the rounds are reported. Writes --out (JSON) and prints a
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


def _physics_seconds(plant) -> float:
    """Seconds spent inside ``mj_step`` by the plant's MjData since they were reset (MuJoCo's
    own step timer, summed over threads or members): the physics share of an episode."""
    import mujoco

    datas = plant._batched._datas if plant._batched is not None else plant._pool
    return float(sum(d.timer[mujoco.mjtTimer.mjTIMER_STEP].duration for d in datas))


def _episode(plant_kw: dict, roots: np.ndarray, seconds: float) -> tuple[float, float, float]:
    """(wall time, CPU time of the process's threads, seconds inside mj_step) of one batch
    of closed-loop episodes on a MuJoCo plant built from kw."""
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
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(ctrl, plant, scen.reference, scen.pose0, n, speeds0=scen.speeds0,
                   record=False, window=scen.window)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    physics = _physics_seconds(plant)
    if res.diverged.any():
        raise RuntimeError(f"{int(res.diverged.sum())} benchmark runs diverged: {plant_kw}")
    return wall, cpu, physics


def _loop(pool, cores, roots, seconds) -> tuple[float, float, float]:
    """The stepping loop, the batch split over the worker processes: (wall, summed CPU,
    summed physics)."""
    t0 = time.perf_counter()
    parts = np.array_split(roots, cores)
    futs = [pool.submit(_episode, {"stepping": "loop"}, p, seconds) for p in parts if len(p)]
    got = [f.result() for f in futs]
    return time.perf_counter() - t0, sum(g[1] for g in got), sum(g[2] for g in got)


def _fast_models(text: str) -> dict:
    """{name: plant options} of --fast "timestep:cone:track,..."."""
    out = {}
    for item in text.split(","):
        ts, cone, track = item.split(":")
        out[f"fast {float(ts) * 1e3:g} ms {cone}"] = dict(timestep=float(ts), cone=cone,
                                                         effective_track=float(track))  # fmt: skip
    return out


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


def _record(rows, variant, times, batch, seconds):
    wall, cpu, physics = times
    rows.append({"variant": variant, "wall_s": wall, "sims_per_s": batch / wall,
                 "cpu_s_per_sim": cpu / batch, "physics_s_per_sim": physics / batch,
                 "episode_s": seconds, "batch": batch, "load1": os.getloadavg()[0]})  # fmt: skip
    print(f"  {variant:<20} {batch / wall:7.2f} sims/s, {cpu / batch:.3f} CPU s per sim, "
          f"{physics / batch:.3f} s of it in mj_step ({wall:.1f} s, load "
          f"{rows[-1]['load1']:.1f})", flush=True)  # fmt: skip


def measure(a) -> dict:
    roots = np.random.default_rng(0).uniform(0.88, 0.99, (a.batch, 2))
    fast = _fast_models(a.fast)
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
            for name, kw in fast.items():
                _record(rows, name, _episode(kw | ref, roots, a.seconds), a.batch, a.seconds)
            step = {"reference": step_cost(0.002, "elliptic")}
            step |= {k: step_cost(kw["timestep"], kw["cone"]) for k, kw in fast.items()}
            steps.append(step | {"load1": os.getloadavg()[0]})
    return {"rows": rows, "step_cost": steps, "fast": fast}


def summary(res: dict) -> dict:
    med = {}
    variants = list(dict.fromkeys(r["variant"] for r in res["rows"]))
    for v in variants:
        rs = [r for r in res["rows"] if r["variant"] == v]
        med[v] = {"sims_per_s": statistics.median(r["sims_per_s"] for r in rs),
                  "cpu_s_per_sim": statistics.median(r["cpu_s_per_sim"] for r in rs),
                  "physics_s_per_sim": statistics.median(r["physics_s_per_sim"] for r in rs),
                  "load1": [round(r["load1"], 2) for r in rs]}  # fmt: skip
        med[v]["over_loop"] = med[v]["sims_per_s"] / med["loop"]["sims_per_s"]
    med["us_per_step"] = {k: statistics.median(s[k] for s in res["step_cost"])
                          for k in res["step_cost"][0] if k != "load1"}  # fmt: skip
    return med


def table(med: dict, a) -> str:
    names = {"loop": f"stepping loop, {a.cores} processes",
             "rollout": f"rollout, reference model, {a.cores} threads"}  # fmt: skip
    lines = [f"| path | sims/s of {a.seconds:g} s episodes (median of {a.runs}) | × loop | "
             f"CPU s per sim | {a.cores} / CPU s per sim | s in mj_step per sim | "
             f"{a.cores} / s in mj_step | load averages |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for v, m in med.items():
        if isinstance(m, dict) and "sims_per_s" in m:
            label = names.get(v, f"rollout, {v}, {a.cores} threads")
            lines.append(
                f"| {label} | {m['sims_per_s']:.2f} | {m['over_loop']:.2f} | "
                f"{m['cpu_s_per_sim']:.3f} | {a.cores / m['cpu_s_per_sim']:.2f} | "
                f"{m['physics_s_per_sim']:.3f} | {a.cores / m['physics_s_per_sim']:.2f} | "
                f"{m['load1']} |"
            )
    steps = ", ".join(f"{k} {v:.1f}" for k, v in med["us_per_step"].items())
    return "\n".join(lines + ["", f"µs per MuJoCo step (one core, median of {a.runs}): {steps}"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=8, help="episodes per measurement")
    ap.add_argument("--runs", type=int, default=5, help="interleaved rounds (median)")
    ap.add_argument("--seconds", type=float, default=60.0, help="episode length, s")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument(
        "--fast",
        default="0.005:elliptic:0.7399,0.01:elliptic:0.9041",
        help="cheaper models timestep:cone:effective_track,...",
    )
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
