"""The Sec. 5 square with every controller: the peak position error after each corner.

Runs LI (C1..C3, the experiments config's fallback roots), VFO, Kanayama (its fallback
gains) and the field's trackers at their home projects' defaults on the square of
configs/experiments.toml (Pioneer model with its limits, robot at rest at the origin),
and prints a Markdown table: the largest time-indexed error |z_ref − z| between one
corner and the next, and the MPC's solve time per step. docs/trackers.md shows its output.

    python scripts/trackers_square.py [--horizons 15,30]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from linterp.core.baselines import VFO, Kanayama
from linterp.core.controllers import LinearInterpolation
from linterp.core.ltvlqr import LQR_DEFAULTS, LTVLQR
from linterp.core.mpc import LTVMPC
from linterp.core.pathmetrics import path_metrics
from linterp.core.paths import RPP_DEFAULTS, PurePursuit, Stanley
from linterp.core.trackers import Ramsete
from linterp.native.loop import closed_loop
from linterp.scenario.config import load_config
from linterp.scenario.sec5 import experiment_scenario


def controllers(cfg, Ts: float, horizons):
    out = {}
    for lab, p in (("C1", 0), ("C2", 1), ("C3", 2)):
        roots = np.array([cfg.get(f"gains.{lab}.roots")])
        out[f"LI {lab} (p = {p})"] = LinearInterpolation.from_roots(roots, Ts)
    out["VFO (C4)"] = VFO(cfg.get("gains.C4.k_p"), cfg.get("gains.C4.k_a"), Ts)
    out["Kanayama (C5)"] = Kanayama(
        *(cfg.get(f"gains.C5.{k}") for k in ("K_x", "K_y", "K_theta")), Ts
    )
    out["RAMSETE (b 2.0, ζ 0.7)"] = Ramsete(2.0, 0.7, Ts)
    out["LTV-LQR (WPILib tolerances)"] = LTVLQR(*LQR_DEFAULTS.values(), Ts)
    out["Stanley (k_e 0.5, k_s 1, k_h 2, d 0)"] = Stanley(0.5, 1.0, 2.0, 0.0, Ts)
    out["pure pursuit (lookahead 0.6 m)"] = PurePursuit(**RPP_DEFAULTS, Ts=Ts)
    out["RPP (Nav2 defaults)"] = PurePursuit.regulated(Ts)
    for H in horizons:
        out[f"LTV-MPC, preview {H * Ts:g} s"] = LTVMPC(*LQR_DEFAULTS.values(), Ts, horizon=H)
    return out


def path_distance(x, y, ref) -> np.ndarray:
    """Distance of each (x, y) to the reference's polyline (the geometric error)."""
    ax, ay = ref.x[:-1, None], ref.y[:-1, None]
    dx, dy = np.diff(ref.x)[:, None], np.diff(ref.y)[:, None]
    L2 = np.maximum(dx * dx + dy * dy, 1e-300)
    t = np.clip(((x - ax) * dx + (y - ay) * dy) / L2, 0.0, 1.0)
    return np.hypot(ax + t * dx - x, ay + t * dy - y).min(axis=0)


def corner_peaks(res, ref, Ts: float, side: float, speed: float) -> list[float]:
    """Per corner 1..3: the peak time-indexed error, then the peak distance to the path."""
    x, y = res.states[:, 0, 0], res.states[:, 1, 0]
    err = np.hypot(x - ref.x, y - ref.y)
    geo = path_distance(x, y, ref)
    leg = int(round(side / speed / Ts))
    legs = [slice(c * leg, (c + 1) * leg) for c in (1, 2, 3)]
    return [float(err[s].max()) for s in legs] + [float(geo[s].max()) for s in legs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="15,30", help="MPC preview horizons in samples")
    args = ap.parse_args()
    cfg = load_config("configs/experiments.toml")
    scen = experiment_scenario("square", cfg)
    Ts, ref = scen.reference.Ts, scen.reference
    side, speed = cfg.get("experiments.square.side"), cfg.get("experiments.square.speed")
    head = ["controller", "time-indexed peak after corner 1, 2, 3 (m)",
            "distance to the path, peak after corner 1, 2, 3 (m)", "C^Φ (eq. 25)",
            "cross-track RMS / P95 (m)", "lag mean (m)", "time to complete (s)", "ms per step"]  # fmt: skip
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, ctrl in controllers(cfg, Ts, [int(h) for h in args.horizons.split(",")]).items():
        t0 = time.perf_counter()
        res = closed_loop(ctrl, scen.run_plant(), ref, scen.pose0, scen.n_steps,
                          speeds0=scen.speeds0, record=True, window=scen.window)  # fmt: skip
        ms = (time.perf_counter() - t0) / scen.n_steps * 1e3
        if isinstance(ctrl, LTVMPC):
            ms = float(np.median(ctrl.timing)) * 1e3
        pk = corner_peaks(res, ref, Ts, side, speed)
        peaks = (
            ", ".join(f"{p:.3f}" for p in pk[:3]) + " | " + ", ".join(f"{p:.3f}" for p in pk[3:])
        )
        g = {k: float(v[0]) for k, v in path_metrics(res.states, ref).items()}
        geo = f"{g['cross_track_rms']:.3f} / {g['cross_track_p95']:.3f} | {g['lag_mean']:.3f}"
        geo += f" | {g['time_to_complete']:.1f}"
        print(f"| {name} | {peaks} | {res.metrics()['cost'][0]:.3g} | {geo} | {ms:.3f} |")


if __name__ == "__main__":
    main()
