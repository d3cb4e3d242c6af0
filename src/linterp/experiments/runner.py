"""The paper's Section 5 experiments, in simulation: square, disturbance, circles.

Each experiment runs a list of controllers (C1–C3: the LI controller with p = 0, 1, 2;
C4: VFO; C5: Kanayama) against one reference and one plant and writes

* ``{experiment}_{label}.parquet`` — the time series of one run per controller:
  ``t, x, y, theta[, v_robot, w_robot], x_ref, y_ref, V, W, e_x, e_y, in_window,
  cum_cost`` (``v_robot, w_robot``: the dynamic plant's measured speeds; ``V, W``: the
  commands — no two names differ only in case)
  (plus ``segment`` for the circles); metadata ``linterp`` (JSON) holds the controller,
  its gains and their source, the plant, the status and the scenario;
* ``disturbance_metrics.parquet`` — for the disturbance experiment, one row per
  (controller, seed): ``controller, seed, cost, iae, ise, effort, peak_V, peak_W,
  status, reversing_share`` (the share of the run's commands with V < 0);
* ``disturbance_band.parquet`` — the same seeds over time, for the figure: per
  controller, quantity (``x, y, e, cum_cost, V, W``) and sample, the 10 %, 50 % and 90 %
  quantiles over the seeds (``t, controller, quantity, q_lo, q50, q_hi``; a diverged
  seed counts up to its divergence only);
* ``{experiment}.png`` — the layout of the paper's Figs. 4–6;
* ``summary.md`` — every number read back from the Parquet files
  (:func:`linterp.report.experiments.write_summary`).

The scenarios are those of :mod:`linterp.scenario.sec5`; the choices the paper leaves
open are documented in ``configs/experiments.toml`` and in docs/experiments.md.

pandas, pyarrow and matplotlib are imported inside the functions that need them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.baselines import VFO, Kanayama
from ..core.controllers import LinearInterpolation
from ..core.engine import SimulationResult
from ..core.gains import gains_from_roots
from ..errors import LinterpError
from ..io.names import experiment_band, experiment_metrics, experiment_run, tune_filename
from ..io.results import best_from_tuning, write_frame
from ..plants import Pioneer
from ..report.experiments import LABELS, plot_experiment
from ..scenario.scenario import Scenario

__all__ = [
    "ControllerSpec",
    "build_controller",
    "parse_controllers",
    "resolve_specs",
    "run_experiment",
]


# ----------------------------------------------------------------------------- controllers


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of an experiment: label (C1..C5), family, gains, where they came from."""

    label: str
    kind: str  # "li", "vfo", "kanayama"
    params: dict
    source: str
    v_law: str = "lsq"
    theta_ref0: str = "state"
    # LI anti-windup options (our extension, not the paper's): keyword arguments of
    # LinearInterpolation (antiwindup, limits, clamp, saturate_output); empty = none
    options: dict = field(default_factory=dict)

    def describe(self) -> str:
        """Legend text: family and gains."""
        if self.kind == "li":
            p = len(self.params.get("K", []))
            gains = [f"k={self.params['k']:.3g}"] + [
                f"K{j + 1}={v:.3g}" for j, v in enumerate(self.params.get("K", []))
            ]
            aw = self.options.get("antiwindup", "none")
            gate = self.options.get("gate")
            aw += f", gate {gate:g} m" if gate is not None else ""
            extra = f" + anti-windup {aw}" if aw != "none" and p else ""
            return f"{self.label} LI p={p} ({', '.join(gains)}){extra}"
        name = {"vfo": "VFO", "kanayama": "Kanayama"}[self.kind]
        gains = ", ".join(f"{k}={v:.3g}" for k, v in self.params.items())
        return f"{self.label} {name} ({gains})"


def build_controller(spec: ControllerSpec, Ts: float, batch: int = 1):
    """A batched controller (every row the same gains) from a spec."""
    P = spec.params
    if spec.kind == "li":
        K = np.tile(np.asarray(P.get("K", []), dtype=float).reshape(1, -1), (batch, 1))
        return LinearInterpolation(
            k=np.full(batch, float(P["k"])),
            K=K,
            Ts=Ts,
            v_law=spec.v_law,
            theta_ref0=spec.theta_ref0,
            name=spec.label,
            **spec.options,
        )
    if spec.kind == "vfo":
        return VFO(np.full(batch, P["k_p"]), np.full(batch, P["k_a"]), Ts, name=spec.label)
    if spec.kind == "kanayama":
        return Kanayama(
            np.full(batch, P["K_x"]),
            np.full(batch, P["K_y"]),
            np.full(batch, P["K_theta"]),
            Ts,
            name=spec.label,
        )
    raise LinterpError(f"controller kind must be one of li, vfo, kanayama; got {spec.kind!r}")


# ----------------------------------------------------------------------------- running


def _time_series(res: SimulationResult, run: int, segment):
    import pandas as pd

    S = res.states[:, :, run]
    ex, ey = res.errors
    cols = {"t": res.t, "x": S[:, 0], "y": S[:, 1], "theta": S[:, 2]}
    if S.shape[1] >= 5:
        cols["v_robot"], cols["w_robot"] = S[:, 3], S[:, 4]  # not "v" beside the command "V"
    cols.update(
        x_ref=res.x_ref,
        y_ref=res.y_ref,
        V=np.append(res.V[:, run], np.nan),  # no control at the last sample
        W=np.append(res.W[:, run], np.nan),
        e_x=ex[:, run],
        e_y=ey[:, run],
    )
    ws = res.window_start[run]
    cols["in_window"] = (
        (np.arange(res.n_steps + 1) >= ws) if ws >= 0 else np.zeros(res.n_steps + 1, dtype=bool)
    )
    cols["cum_cost"] = res.cumulative_cost()[:, run]
    if segment is not None:
        cols["segment"] = np.asarray(segment, dtype=float)[: res.n_steps + 1]
    return pd.DataFrame(cols)


def _reversing(res: SimulationResult) -> np.ndarray:
    """Per run: the share of its finite commands V with V < 0 (driving backwards)."""
    V = np.asarray(res.V, dtype=float)
    fin = np.isfinite(V)
    return np.where(fin, V < 0, False).sum(axis=0) / np.maximum(fin.sum(axis=0), 1)


def _peaks(res: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    return np.abs(res.V).max(axis=0), np.abs(res.W).max(axis=0)


def _representative(costs: dict[str, np.ndarray]) -> int:
    """The seed whose costs are, over all controllers, nearest their medians (in log)."""
    score = None
    for c in costs.values():
        c = np.asarray(c, dtype=float)
        fin = np.isfinite(c) & (c > 0)
        if not fin.any():
            continue
        med = np.log(np.median(c[fin]))
        d = np.where(fin, np.abs(np.log(np.where(fin, c, 1.0)) - med), np.inf)
        score = d if score is None else score + d
    return 0 if score is None else int(np.argmin(score))


def _metrics_frame(scen: Scenario, specs: list[ControllerSpec], results: dict, rep: int):
    """One row per (controller, seed) of a disturbed experiment, and its metadata."""
    import pandas as pd

    d = scen.disturbance
    rows = []
    for spec in specs:
        r = results[spec.label]
        pv, pw = _peaks(r)
        cols = {"controller": spec.label, "seed": np.arange(d.runs, dtype=np.int64)}
        cols |= r.metrics()
        cols |= {"peak_V": pv, "peak_W": pw, "status": r.status}
        cols["reversing_share"] = _reversing(r)
        rows.append(pd.DataFrame(cols))
    meta = {
        "experiment": scen.name,
        "runs": d.runs,
        "seed": d.seed,
        "bound": d.bound,
        "representative": rep,
        "draws": f"SeedSequence({d.seed}, spawn_key=(m,)) -> default_rng, m = 0..{d.runs - 1}",
        "controllers": {s.label: _spec_meta(s) for s in specs},
        "scenario": scen.notes,
    }
    return pd.concat(rows, ignore_index=True), meta


_BAND_QUANTILES = (0.1, 0.5, 0.9)


def _band_frame(scen: Scenario, specs: list[ControllerSpec], results: dict):
    """Quantiles over the seeds of each controller's path, error, cost and commands."""
    import pandas as pd

    frames = []
    for spec in specs:
        r = results[spec.label]
        n = np.arange(r.n_steps + 1)[:, None]
        alive = (r.diverged_at[None, :] < 0) | (n <= r.diverged_at[None, :])
        ex, ey = r.errors
        series = {
            "x": r.states[:, 0],
            "y": r.states[:, 1],
            "e": np.hypot(ex, ey),
            "cum_cost": r.cumulative_cost(),
            "V": r.V,
            "W": r.W,
        }
        for name, v in series.items():
            # a diverged seed counts up to its divergence only (controls: before it)
            ok = (
                alive[: len(v)]
                if name not in ("V", "W")
                else (n[:-1] < r.diverged_at) | (r.diverged_at < 0)
            )
            with np.errstate(all="ignore"):
                q = np.nanquantile(np.where(ok, v, np.nan), _BAND_QUANTILES, axis=1)
            frames.append(pd.DataFrame({
                "t": r.t[: len(v)], "controller": spec.label, "quantity": name,
                "q_lo": q[0], "q50": q[1], "q_hi": q[2],
            }))  # fmt: skip
    meta = {"experiment": scen.name, "runs": scen.disturbance.runs, "band": [0.1, 0.9]}
    return pd.concat(frames, ignore_index=True), meta


def _run_meta(scen: Scenario, spec: ControllerSpec, r: SimulationResult, run: int) -> dict:
    return {
        "experiment": scen.name,
        "plant": getattr(scen.plant, "name", str(scen.plant)),
        "reference": scen.reference.name,
        "Ts": scen.Ts,
        "status": str(r.status[run]),
        "diverged_at": int(r.diverged_at[run]),
        "window_start": int(r.window_start[run]),
        "run": int(run),
        **_spec_meta(spec),
        "scenario": scen.notes,
    }


def run_experiment(
    scen: Scenario, specs: list[ControllerSpec], out_dir: str | Path, variant: str = ""
) -> dict:
    """Run every controller in the scenario, write the Parquet files and the figure.

    With a disturbance every controller runs the scenario's seeds as one batch; the
    time-series files hold the representative seed, the band file every seed's
    quantiles. ``variant`` says how this run differs from the configured one (the
    figure's title names it). Returns {"files": [...], "figure": path,
    "representative": seed or None, "results": {label: SimulationResult}}.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not specs:
        raise LinterpError("controllers must name at least one of C1..C5", param="controllers")
    batch = scen.batch or 1
    results = {s.label: scen.run(build_controller(s, scen.Ts, batch)) for s in specs}
    rep, files = None, []
    if scen.batch is not None:
        rep = _representative({k: r.metrics()["cost"] for k, r in results.items()})
        frame, meta = _metrics_frame(scen, specs, results, rep)
        files.append(write_frame(frame, meta, out / experiment_metrics(scen.name)))
        band, bmeta = _band_frame(scen, specs, results)
        files.append(write_frame(band, bmeta, out / experiment_band(scen.name)))
    run = 0 if rep is None else rep
    for spec in specs:
        r = results[spec.label]
        df = _time_series(r, run, scen.segment)
        target = out / experiment_run(scen.name, spec.label)
        meta = _run_meta(scen, spec, r, run) | {"variant": variant}
        files.append(write_frame(df, meta, target))
    fig = plot_experiment(out, scen.name, [s.label for s in specs])
    return {"files": files, "figure": fig, "representative": rep, "results": results}


def _spec_meta(spec: ControllerSpec) -> dict:
    return {
        "controller": spec.label,
        "kind": spec.kind,
        "params": spec.params,
        "source": spec.source,
        "legend": spec.describe(),
        "v_law": spec.v_law if spec.kind == "li" else None,
        **({"options": spec.options} if spec.options else {}),
    }


_LI_P = {"C1": 0, "C2": 1, "C3": 2}
_BASELINE = {"C4": ("vfo", ("k_p", "k_a")), "C5": ("kanayama", ("K_x", "K_y", "K_theta"))}


def parse_controllers(text: str) -> list[str]:
    """``"C1,C3"`` → ["C1", "C3"] (order kept, duplicates removed)."""
    out = []
    for part in str(text).split(","):
        lab = part.strip().upper()
        if lab not in LABELS:
            raise LinterpError(
                f"controllers must be labels from {', '.join(LABELS)} separated by commas; "
                f"got {part.strip()!r}",
                param="controllers",
            )
        if lab not in out:
            out.append(lab)
    if not out:
        raise LinterpError(
            f"controllers must name at least one of {', '.join(LABELS)}", param="controllers"
        )
    return out


def _li_spec(lab: str, cfg, results: Path, use_tuning: bool) -> ControllerSpec:
    """C1..C3: the best run of ``tune_li_lsq_p{p}.parquet``, else the config's roots."""
    p = _LI_P[lab]
    v_law = cfg.get("controller.v_law") or "lsq"
    cols = ["k"] + [f"K{j + 1}" for j in range(p)]
    path = results / tune_filename(p, v_law)
    found = best_from_tuning(path, cols) if use_tuning else None
    if found:
        vals, source = found
        params = {"k": vals["k"], "K": [vals[c] for c in cols[1:]]}
    else:
        roots = cfg.get(f"gains.{lab}.roots")
        if roots is None:
            raise LinterpError(
                f"no tuning file {path} and no config key 'gains.{lab}.roots' "
                f"({p + 1} roots in (0, 1)) for {lab}"
            )
        k, K = gains_from_roots(np.asarray([roots], dtype=float), cfg.get("simulation.Ts"))
        params = {"k": float(k[0]), "K": [float(v) for v in K[0]]}
        source = f"config gains.{lab}.roots = {list(roots)}"
    theta_ref0 = cfg.get("controller.theta_ref0") or "state"
    return ControllerSpec(lab, "li", params, source, v_law, theta_ref0, _li_options(cfg))


def _baseline_spec(lab: str, cfg, results: Path, use_tuning: bool) -> ControllerSpec:
    """C4, C5: the best run of ``tune_{family}_p0.parquet``, else the config's gains."""
    fam, cols = _BASELINE[lab]
    path = results / tune_filename(0, controller=fam)  # tune_vfo_p0.parquet
    if not path.is_file() and (results / f"tune_{fam}.parquet").is_file():
        path = results / f"tune_{fam}.parquet"
    found = best_from_tuning(path, list(cols)) if use_tuning else None
    if found:
        params, source = found
    else:
        params = {c: cfg.get(f"gains.{lab}.{c}") for c in cols}
        missing = [c for c, v in params.items() if v is None]
        if missing:
            raise LinterpError(
                f"no tuning file {path} and config keys "
                f"{', '.join(f'gains.{lab}.{c}' for c in missing)} missing for {lab}"
            )
        source = "config " + ", ".join(f"gains.{lab}.{c} = {v:g}" for c, v in params.items())
    spec = ControllerSpec(lab, fam, params, source)
    build_controller(spec, cfg.get("simulation.Ts"))  # validates the gains now
    return spec


def resolve_specs(
    cfg, labels: list[str], results_dir: str | Path | None = None
) -> list[ControllerSpec]:
    """Gains for each label: the best run of the tuning file if present (and
    ``experiments.use_tuning``), else the config's ``gains.*`` values."""
    results = Path(results_dir or cfg.get("experiments.results") or "results")
    if results.exists() and not results.is_dir():
        raise LinterpError(
            f"results '{results}' (tuning files directory) is not a directory", param="results"
        )
    use_tuning = cfg.get("experiments.use_tuning")
    use_tuning = True if use_tuning is None else use_tuning
    return [
        (_li_spec if lab in _LI_P else _baseline_spec)(lab, cfg, results, use_tuning)
        for lab in labels
    ]


def _li_options(cfg) -> dict:
    """LinearInterpolation anti-windup keywords from ``[controller]`` (empty when off, so
    the controller and the files' metadata are those of the paper's controller)."""
    mode = cfg.get("controller.antiwindup") or "none"
    sat = bool(cfg.get("controller.saturate_output"))
    opts: dict = {}
    if mode != "none":
        opts["antiwindup"] = mode
    if mode == "conditional" or sat:
        limits = cfg.get("controller.limits")
        if limits is None:
            ref = Pioneer()  # the model's own command limits when the config gives none
            limits = (
                cfg.get("plant.u_max") or ref.u_max,
                cfg.get("plant.w_max") or ref.w_max,
            )
        opts["limits"] = tuple(float(v) for v in limits)
    if mode == "clamp":
        clamp = cfg.get("controller.clamp")
        if clamp is None:
            raise LinterpError(
                "config key 'controller.clamp' (a number > 0, m and rad) is required by "
                "controller.antiwindup = 'clamp'"
            )
        opts["clamp"] = float(clamp)
    if sat:
        opts["saturate_output"] = True
    gate = cfg.get("controller.gate")
    if gate is not None:
        if mode != "conditional":
            raise LinterpError(
                "config key 'controller.gate' needs controller.antiwindup = 'conditional'"
            )
        opts["gate"] = float(gate)
    return opts
