"""Where the optimum lies when the roots may leave the paper's box (docs/optimisers.md).

With the open box (0.001, 0.999), CMA-ES (several seeds, the best kept) per p on the
Table 1 scenario and on the ``robust`` scenario set (cvar:0.9 of the reach cost), and
the same in the paper's box (0.88, 0.99) for comparison. Then cost against the roots:
for p = 0 cost against k = r1 over the open interval; for p = 1 the (r1, r2) plane; for
p = 2 the (r1, r2) plane through the optimum's r3. Writes optimum.json, optimum.md and
cost_vs_root.png into ``--out``, and pair.json: the open-box optimum on Table 1 with a
complex-conjugate root pair (p = 1, 2).

    PYTHONPATH=src python benchmarks/true_optimum.py --out benchmarks/results/optimum
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from linterp.report.plots import pyplot, save_figure
from linterp.scenario.config import config_from_dict, load_config
from linterp.scenario.sets import load_scenario_set
from linterp.tuning.optimize import ROOT_BOXES
from linterp.tuning.sampling import run_chunk
from linterp.tuning.search import SetEvaluator, search_set, search_single
from linterp.tuning.spec import resolve_run

ROBUST = dict(n_scenarios=32, objective="cvar:0.9", cost="reach")


def _config(box: str):
    cfg = load_config()
    data = json.loads(json.dumps(cfg.data))
    data["tuning"]["root_low"], data["tuning"]["root_high"] = ROOT_BOXES[box]
    return config_from_dict(data, source=f"table1, roots {box}")


def _edge(roots: np.ndarray, lo: float, hi: float) -> str:
    span = hi - lo
    at = [("low" if r - lo < 0.01 * span else "high" if hi - r < 0.01 * span else "in")
          for r in roots]  # fmt: skip
    return "interior" if set(at) == {"in"} else "edge (" + ", ".join(at) + ")"


def _best(case: str, box: str, p: int, seeds: int, budget: int, jobs: int) -> dict:
    cfg, best = _config(box), None
    for seed in range(seeds):
        spec = resolve_run(cfg, p, seed=seed, jobs=jobs)
        if case == "table1":
            _, tr = search_single(spec, "cmaes", budget)
        else:
            _, tr = search_set(load_scenario_set("robust-v1"), spec, "cmaes", budget, **ROBUST)
        b = int(np.argmin(tr.cost))
        if best is None or tr.cost[b] < best["cost"]:
            best = {"cost": float(tr.cost[b]), "roots": tr.draws[b].tolist(), "seed": seed}
    lo, hi = ROOT_BOXES[box]
    best.update(case=case, box=box, p=p, where=_edge(np.array(best["roots"]), lo, hi))
    return best


def _pair(p: int, seeds: int, budget: int, jobs: int) -> dict:
    """Table 1, open box, p − 1 real roots and a complex pair (``--complex-pair``)."""
    from linterp.core.families import LI_PAIR

    best = None
    for seed in range(seeds):
        spec = resolve_run(_config("open"), p, seed=seed, controller=LI_PAIR, jobs=jobs)
        res, tr = search_single(spec, "cmaes", budget)
        b = int(np.argmin(tr.cost))
        if best is None or tr.cost[b] < best["cost"]:
            gains = {c: float(res.columns[c][b]) for c in res.param_columns}
            best = {"cost": float(tr.cost[b]), "draws": dict(zip(spec.draw_columns,
                    tr.draws[b].tolist(), strict=True)), "gains": gains, "seed": seed}  # fmt: skip
    return {"case": "table1", "box": "open", "p": p, "complex_pair": True, **best}


def _costs(case: str, p: int, draws: np.ndarray, jobs: int, seed: int = 0) -> np.ndarray:
    # on the set, the seed draws the scenarios too: the optimum's own seed, its own objective
    spec = resolve_run(_config("open"), p, jobs=jobs, seed=seed)
    if case == "table1":
        return run_chunk(spec, draws, threads=jobs)["cost"]
    ev = SetEvaluator(load_scenario_set("robust-v1"), spec, **ROBUST)
    return ev(draws)["cost"]


def _figure(opt: dict, out: Path, jobs: int) -> Path:
    plt = pyplot()
    lo, hi = ROOT_BOXES["open"]
    a, b = ROOT_BOXES["paper"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    r = np.linspace(lo, hi, 300)[:, None]
    for case, colour in (("table1", "#0072B2"), ("robust", "#D55E00")):
        rr = r if case == "table1" else r[::3]
        o = opt[(case, "open", 0)]
        c = _costs(case, 0, rr, jobs, o["seed"])
        label = case if case == "table1" else f"robust, cvar:0.9 (scenarios of seed {o['seed']})"
        axes[0].plot(rr[:, 0], c, ".-", ms=2, color=colour, label=label)
        axes[0].plot(o["roots"][0], o["cost"], "*", ms=12, color=colour, mec="k")
    axes[0].axvspan(a, b, color="0.85", label="paper's box (0.88, 0.99)")
    axes[0].set(xlabel="k = r1", ylabel="cost (log)", yscale="log", title="p = 0: cost against k")
    axes[0].legend(fontsize=7)
    g = np.linspace(0.02, 0.98, 70)
    for ax, p in zip(axes[1:], (1, 2), strict=True):
        R1, R2 = np.meshgrid(g, g, indexing="ij")
        cols = [R1.ravel(), R2.ravel()]
        o = opt[("table1", "open", p)]
        if p == 2:
            cols.append(np.full(R1.size, o["roots"][2]))
        C = _costs("table1", p, np.column_stack(cols), jobs).reshape(R1.shape)
        im = ax.pcolormesh(g, g, np.log10(np.where(np.isfinite(C), C, np.nan)).T, shading="auto")
        fig.colorbar(im, ax=ax, label="log10 cost (white: diverged)")
        ax.plot(o["roots"][0], o["roots"][1], "*", ms=12, color="w", mec="k", label="optimum")
        ax.add_patch(plt.Rectangle((a, a), b - a, b - a, fill=False, ec="r", lw=1.2,
                                   label="paper's box"))  # fmt: skip
        extra = "" if p == 1 else f", r3 = {o['roots'][2]:.3f}"
        ax.set(xlabel="r1", ylabel="r2", title=f"Table 1, p = {p}: cost over (r1, r2){extra}")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return save_figure(fig, out / "cost_vs_root.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/optimum"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budget", type=int, default=1500)
    ap.add_argument("--robust-seeds", type=int, default=3)
    ap.add_argument("--robust-budget", type=int, default=300)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--pair-only", action="store_true", help="only the complex-pair runs")
    ap.add_argument("--figure-only", action="store_true", help="redraw from optimum.json")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.figure_only:
        pairs = [_pair(p, a.seeds, a.budget, a.jobs) for p in (1, 2)]
        (a.out / "pair.json").write_text(json.dumps(pairs, indent=1) + "\n")
        print("\n".join(json.dumps(r) for r in pairs), flush=True)
    if a.pair_only:
        return
    if a.figure_only:  # redraw from optimum.json
        rows = json.loads((a.out / "optimum.json").read_text())
        _figure({(r["case"], r["box"], r["p"]): r for r in rows}, a.out, a.jobs)
        return
    t0, opt = time.perf_counter(), {}
    for case in ("table1", "robust"):
        seeds, budget = (
            (a.seeds, a.budget) if case == "table1" else (a.robust_seeds, a.robust_budget)
        )
        for box in ("paper", "open"):
            for p in (0, 1, 2):
                opt[(case, box, p)] = _best(case, box, p, seeds, budget, a.jobs)
                print(json.dumps(opt[(case, box, p)]), flush=True)
    _figure(opt, a.out, a.jobs)
    rows = list(opt.values())
    (a.out / "optimum.json").write_text(json.dumps(rows, indent=1) + "\n")
    lines = ["| case | box | p | best cost | roots | where |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['box']} | {r['p']} | {r['cost']:.5g} | "
              f"{', '.join(f'{v:.4f}' for v in r['roots'])} | {r['where']} |" for r in rows]  # fmt: skip
    (a.out / "optimum.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
