"""Every kind of table linterp writes, declared in one place, and the one reader of them.

A table is a Parquet file with linterp's JSON metadata (:data:`~linterp.io.results.
META_KEY`). Its kind is what wrote it:

======================  ==========================================  ===================
kind                    written by                                  best row by
======================  ==========================================  ===================
``montecarlo``          ``linterp tune`` (the paper's random draws)  ``cost``
``search``              ``linterp search --method …``                ``cost``
``gains``               ``experiment --gains robust`` (one row)      ``cost``
``candidates``          ``linterp robust`` (``*_candidates``)        ``objective``
``matrix``              ``linterp robust`` (``*_matrix``)            —
``history``             every search (``*_history``)                 —
``validation``          ``linterp validate``                         —
``experiment``          ``linterp experiment``                       —
======================  ==========================================  ===================

:func:`read_table` opens a file, finds its kind from its metadata and columns, refuses a
kind the caller cannot use (one line naming the file, its kind and what is accepted),
then checks that kind's metadata, columns and values. :meth:`Table.best_row` picks the
minimum of the kind's own objective among the rows that are ``ok`` and finite: a NaN is
never the best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LinterpError

__all__ = ["GAINS_KINDS", "KINDS", "Kind", "Table", "kind_of", "read_table"]


@dataclass(frozen=True)
class Kind:
    """One kind of table: its name, what it is (for messages), whether it holds one gain
    vector per row (``gains``: usable as ``--gains``), the column its best row minimises,
    and whether its metadata carries a run's identity (p, controller, config …)."""

    name: str
    what: str
    gains: bool = False
    objective: str | None = None
    run: bool = True


KINDS = {
    k.name: k
    for k in (
        Kind("montecarlo", "a Monte Carlo tuning table (linterp tune)", True, "cost"),
        Kind("search", "a search table (linterp search)", True, "cost"),
        Kind("gains", "an exported gains table (experiment --gains robust)", True, "cost"),
        Kind("candidates", "a robust candidates table (linterp robust)", True, "objective"),
        Kind("matrix", "a robust cost matrix (one row per candidate and scenario)"),
        Kind("history", "a search history (one row per candidate, in the order tried)"),
        Kind("validation", "a validation table (linterp validate)", run=False),
        Kind("experiment", "an experiment's table (linterp experiment)", run=False),
        Kind("run", "a saved run (simulate --out)", run=False),
    )
}
# the kinds that hold one gain vector per row: what --gains and --from accept
GAINS_KINDS = ("montecarlo", "search", "gains", "candidates")
# the metadata a run's table must hold, with the type of each value
_META_TYPES = {
    "p": (int, "an integer"),
    "n": (int, "an integer"),
    "seed": (int, "an integer"),
    "v_law": ((str, type(None)), "a string"),  # None for the baselines, which have no V law
    "controller": (str, "a string"),
    "config": (dict, "an object"),
}
P_MAX = 20
# a candidates table's columns beside its draws and gains (tuning.robust.aggregates)
CANDIDATE_COLUMNS = ("n_diverged", "feasible", "mean", "quantile:0.5", "quantile:0.95",
                     "cvar:0.9", "max", "saturated_share_mean", "objective")  # fmt: skip
# what a robust run's metadata (candidates, matrix) holds beside the run's identity
_ROBUST_META = {
    "scenario_set": (str, "a string"),
    "n_scenarios": (int, "an integer"),
    "objective": (str, "a string"),
    "cost": (str, "a string"),
    "gain_columns": (list, "a list of column names"),
}


def kind_of(meta: dict, columns) -> Kind:
    """The kind of a table from its metadata (a ``table`` key where the writer set one)
    and its columns."""
    cols = set(columns)
    named = meta.get("table")
    if isinstance(named, str) and named in KINDS:
        return KINDS[named]
    if "experiment" in meta:
        return KINDS["experiment"]
    if "gains_file" in meta or ("label" in meta and "n_scenarios" in meta):
        return KINDS["validation"]
    if "exported_from" in meta:
        return KINDS["gains"]
    if "best_so_far" in cols:
        return KINDS["history"]
    if "scenario_set" in meta or "objective" in cols:
        return KINDS["candidates" if "objective" in cols else "matrix"]
    if "Ts" in meta and "t" in cols:
        return KINDS["run"]
    if str(meta.get("draws", "")).startswith("method ") or meta.get("method") not in (
        None,
        "random",
    ):
        return KINDS["search"]
    return KINDS["montecarlo"]


@dataclass
class Table:
    """A table read and checked by :func:`read_table`."""

    path: Path
    kind: Kind
    df: object  # pandas DataFrame
    meta: dict

    @property
    def objective(self) -> str:
        """The column whose minimum is the best row (``cost``, or a candidates table's
        ``objective``)."""
        return self.kind.objective or "cost"

    def costs(self) -> np.ndarray:
        """The objective column as floats."""
        return self.df[self.objective].to_numpy(dtype=float)

    def best_row(self) -> int:
        """Position of the row of least objective among rows that are ok and finite."""
        vals = self.costs()
        if "status" in self.df.columns:
            vals = np.where(self.df["status"].to_numpy() == "ok", vals, np.inf)
        vals = np.where(np.isfinite(vals), vals, np.inf)  # a NaN is never the best
        if not np.isfinite(vals).any():
            raise LinterpError(
                f"'{self.path}' has no row with status ok and a finite {self.objective} "
                "to take as the best"
            )
        return int(np.argmin(vals))

    def row_of_sim(self, sim: int, what: str = "sim") -> int:
        """Position of the row whose ``sim`` is ``sim``; the message lists the sims."""
        sims = self.df["sim"].to_numpy()
        hit = np.flatnonzero(sims == sim)
        if hit.size != 1:
            have = f"{sims.min()}..{sims.max()}" if sims.size else "none"
            raise LinterpError(
                f"{what} {sim} is not a row of '{self.path}' (its sims: {have})", param=what
            )
        return int(hit[0])


def _open(path: Path, what: str):
    import pyarrow.parquet as pq

    from .results import META_KEY, _open_parquet, metadata_object

    if path.is_dir():
        raise LinterpError(
            f"{what} '{path}' is a directory; give one table (a .parquet file)", param=what
        )
    table = _open_parquet(path, pq.read_table)
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise LinterpError(f"results file '{path}' has no linterp metadata")
    return table, metadata_object(path, raw)


def read_table(path, accept=tuple(KINDS), what: str = "results", exact_rows: bool = False):
    """The :class:`Table` at ``path``, refused in one line unless its kind is one of
    ``accept`` and its metadata, columns and values are those of its kind. ``what``
    names the option the path came from (``gains``, ``from``); ``exact_rows`` asks a
    Monte Carlo table for exactly its ``n`` rows (the report's Table 1)."""
    path = Path(path)
    table, meta = _open(path, what)
    kind = kind_of(meta, table.column_names)
    if kind.name not in accept:
        wanted = ", ".join(KINDS[k].what.split(" (")[0] for k in accept)
        raise LinterpError(f"{what} '{path}' is {kind.what}; give {wanted}", param=what)
    df = table.to_pandas()
    if kind.name in _PLAIN_COLUMNS:
        _check_plain(path, df, _PLAIN_COLUMNS[kind.name])
    if kind.run:
        _check_run_meta(path, meta, kind)
        _check_columns(path, df, meta, kind, exact_rows)
        _check_values(path, df, meta, kind)
    return Table(path, kind, df, meta)


# the numeric columns of the kinds that carry no run identity in their metadata
_PLAIN_COLUMNS = {
    "validation": ("scenario", "cost_reach", "cost_whole", "iae", "diverged_at"),
}


def _check_plain(path: Path, df, columns) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise LinterpError(f"results file '{path}' lacks column(s) {', '.join(missing)}")
    if len(df) == 0:
        raise LinterpError(f"results file '{path}' has 0 rows")
    for c in columns:
        _numeric(path, df, c, finite=False)


def _check_run_meta(path: Path, meta: dict, kind: Kind) -> None:
    """The run's identity in the metadata: keys of the right types, p in range, a
    controller linterp knows, a config that validates, draw columns of that family."""
    from .results import family_of

    types_of = dict(_META_TYPES)
    if kind.name in ("candidates", "matrix"):
        types_of |= _ROBUST_META
    if kind.name == "history":  # a history counts its budget, not n
        del types_of["n"]
        types_of["budget"] = (int, "an integer")
    for key, (types, name) in types_of.items():
        v = meta.get(key)
        if not isinstance(v, types) or isinstance(v, bool):
            raise LinterpError(
                f"results file '{path}': metadata key '{key}' must be {name}; got {v!r}"
            )
    n = meta.get("n", meta.get("budget"))
    if not 0 <= meta["p"] <= P_MAX or n < 1:
        raise LinterpError(
            f"results file '{path}': metadata p = {meta['p']}, n = {n} must be 0..{P_MAX} and >= 1"
        )
    fam = family_of(meta)
    if fam is None:
        from ..core.families import FAMILIES

        raise LinterpError(
            f"results file '{path}': metadata controller {meta['controller']!r} is not one "
            f"of {', '.join(FAMILIES)}"
        )
    _check_config(path, meta["config"])
    for key in ("draw_columns", "gain_columns"):
        _check_name_list(path, meta, key)
    drawn = meta.get("draw_columns")
    if drawn is not None and drawn != fam.draw_columns(meta["p"]):
        raise LinterpError(
            f"results file '{path}': metadata draw_columns {drawn} are not those of "
            f"{fam.name} with p = {meta['p']} ({', '.join(fam.draw_columns(meta['p']))})"
        )


def _check_name_list(path: Path, meta: dict, key: str) -> None:
    v = meta.get(key)
    if v is not None and not (isinstance(v, list) and all(isinstance(s, str) for s in v)):
        raise LinterpError(
            f"results file '{path}': metadata key '{key}' must be a list of column names; got {v!r}"
        )


def _check_config(path: Path, cfg: dict) -> None:
    """A stored config is a resolved one: every section present, every value valid."""
    from ..scenario.config import config_from_dict

    try:
        sections = set(config_from_dict({}).data)
        missing = sorted(sections - set(cfg))
        if missing:
            raise LinterpError(f"lacks section(s) {', '.join(missing)}")
        config_from_dict(cfg)
    except LinterpError as exc:
        raise LinterpError(f"results file '{path}': its stored config {exc}") from None
    except Exception as exc:  # a config of the wrong shape: lists for sections …
        raise LinterpError(
            f"results file '{path}': its stored config is not valid: {exc}"
        ) from None


def _gain_names(meta: dict, fam) -> list[str]:
    if meta.get("gain_columns") is not None:
        return list(meta["gain_columns"])
    return ["k", *(f"K{j + 1}" for j in range(meta["p"]))] if fam.name == "li" else []


def _required(meta: dict, kind: Kind) -> list[str]:
    """The columns a table of ``kind`` with metadata ``meta`` must have."""
    from .results import family_of

    fam = family_of(meta)
    base = ["sim", *fam.draw_columns(meta["p"]), *_gain_names(meta, fam)]
    if kind.name == "candidates":
        return [*base, *CANDIDATE_COLUMNS]
    if kind.name == "matrix":
        return ["sim", "scenario", *_gain_names(meta, fam), "status"]
    if kind.name == "history":
        return ["candidate", *fam.draw_columns(meta["p"]), "cost", "best_so_far"]
    return [*base, "cost", "status"]


def _check_columns(path: Path, df, meta: dict, kind: Kind, exact_rows: bool) -> None:
    """Name, columns and row count agree with the metadata (:func:`~linterp.io.results.
    check_tune_file` for the tables that one run's results make)."""
    from .results import check_tune_file

    if kind.name in ("montecarlo", "search", "gains"):
        check_tune_file(path, df, meta, exact_rows and kind.name == "montecarlo")
    missing = [c for c in _required(meta, kind) if c not in df.columns]
    if missing:
        raise LinterpError(f"results file '{path}' lacks column(s) {', '.join(missing)}")
    if len(df) == 0:
        raise LinterpError(f"results file '{path}' has 0 rows")
    if kind.name == "gains" and len(df) != 1:
        raise LinterpError(f"results file '{path}' has {len(df)} rows; a gains table has one")


def _numeric(path: Path, df, col: str, finite: bool) -> np.ndarray:
    import pandas as pd

    if not (pd.api.types.is_float_dtype(df[col]) or pd.api.types.is_integer_dtype(df[col])):
        raise LinterpError(f"results file '{path}': column '{col}' is {df[col].dtype}, not numbers")
    v = df[col].to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(v) if finite else np.isnan(v))
    if bad.size:
        raise LinterpError(
            f"results file '{path}': column '{col}' is {v[bad[0]]} in row {bad[0]}; "
            "it must be a finite number"
            if finite
            else f"results file '{path}': column '{col}' is NaN in row {bad[0]}"
        )
    return v


def _check_values(path: Path, df, meta: dict, kind: Kind) -> None:
    """Sims unique integers, draws and gains finite, costs >= 0 and never NaN, and a
    run that diverged has an infinite cost."""
    import pandas as pd

    from .results import family_of

    key = "candidate" if kind.name == "history" else "sim"
    if not pd.api.types.is_integer_dtype(df[key]):
        raise LinterpError(
            f"results file '{path}': column '{key}' is {df[key].dtype}, not integers"
        )
    if kind.name != "matrix" and df[key].duplicated().any():
        dup = int(df[key][df[key].duplicated()].iloc[0])
        raise LinterpError(f"results file '{path}': {key} {dup} appears more than once")
    fam = family_of(meta)
    drawn = fam.draw_columns(meta["p"]) if kind.name != "matrix" else []
    for c in [*drawn, *_gain_names(meta, fam)]:
        _numeric(path, df, c, finite=True)
    if fam.name == "li" and drawn:
        _check_gains_of_roots(path, df, meta, fam)
    if kind.objective == "cost":
        _check_costs(path, df)
    elif kind.name == "candidates":  # an infeasible candidate's objective is +inf, not NaN
        _numeric(path, df, "objective", finite=False)


def _check_gains_of_roots(path: Path, df, meta: dict, fam) -> None:
    """The stored k, K_j are those of the stored roots (eqs. 26-27): ``simulate`` rebuilds
    the controller from the roots and ``export`` writes the gains, so a table where the
    two disagree would make the two commands disagree about the same row."""
    p = meta["p"]
    draws = df[fam.draw_columns(p)].to_numpy(dtype=float)
    ctrl = fam.build(draws, p, float(meta["config"]["simulation"]["Ts"]), {})
    want = {"k": np.asarray(ctrl.k, float)} | {
        f"K{j + 1}": np.asarray(ctrl.K, float)[:, j] for j in range(p)
    }
    for name, value in want.items():
        stored = df[name].to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isclose(stored, value, rtol=1e-9, atol=1e-12))
        if bad.size:
            i = int(bad[0])
            raise LinterpError(
                f"results file '{path}': row {i} stores {name} = {stored[i]:.10g}, but its "
                f"roots give {value[i]:.10g} (eqs. 26-27)"
            )


def _check_costs(path: Path, df) -> None:
    cost = _numeric(path, df, "cost", finite=False)
    neg = np.flatnonzero(cost < 0)
    if neg.size:
        raise LinterpError(
            f"results file '{path}': cost {cost[neg[0]]:g} in row {neg[0]} is negative"
        )
    status = df["status"].astype(str).to_numpy()
    odd = sorted(set(status) - {"ok", "diverged"})
    if odd:
        raise LinterpError(f"results file '{path}': status {odd[0]!r} is not ok or diverged")
    lied = np.flatnonzero((status == "diverged") & np.isfinite(cost))
    if lied.size:
        i = int(lied[0])
        raise LinterpError(
            f"results file '{path}': row {i} says diverged beside the finite cost "
            f"{cost[i]:.6g} (a run that diverged costs inf)"
        )


def finite_or_none(x: float) -> float | None:
    """``x``, or None where JSON would need NaN or Infinity."""
    return x if math.isfinite(x) else None
