"""Tuning results as Parquet files: one row per simulation, provenance in the metadata.

Columns: ``sim, r1..r{p+1}, k, K1..K{p}, cost, iae, ise, effort, status, diverged_at,
p, v_law, controller, scenario`` (the draw and gain columns are those of the controller
family; the last four repeat the run's identity on every row, so a concatenation of
files stays meaningful). The file's key-value metadata ``linterp`` holds JSON: the full
resolved config, seed, p, n, v_law, controller, package version, the versions of the
numerical libraries that computed it (``versions``: numpy, and mujoco or scipy where
used) and how the run was split. It holds no wall-clock time, so the same run writes the
same bytes (a re-run of ``make table1`` leaves ``git status`` clean); with
``SOURCE_DATE_EPOCH`` set, that time is recorded as ``created``.

The file names are those of :mod:`linterp.io.names`.

Writes are atomic: the table goes to a temporary file in the destination directory and
is then renamed over the target with ``os.replace``, so an interrupted run never leaves
a half-written file and a failed write never clobbers an existing one.

pandas and pyarrow are imported inside the functions (CLI start-up stays fast).
"""

from __future__ import annotations

import json
import os
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .._files import atomic_path, ensure_writable_dir, ensure_writable_file
from .._version import __version__, library_versions
from ..core.cost import METRICS
from ..errors import LinterpError
from .checkpoints import config_hash
from .names import TUNE_RE, tune_filename, validation_stem

__all__ = [
    "META_KEY",
    "created_time",
    "tune_columns",
    "tune_frame",
    "tune_table",
    "tune_columns_table",
    "history_columns_of",
    "run_metadata",
    "with_versions",
    "read_tune_meta",
    "tune_columns_of",
    "write_table",
    "write_tune",
    "read_tune",
    "check_tune_file",
    "ensure_writable_dir",
    "ensure_writable_file",
    "atomic_path",
    "write_run",
    "write_frame",
    "read_frame",
    "best_from_tuning",
    "columns_table",
    "write_columns",
    "write_history",
    "history_of_table",
    "family_of",
    "check_new_files",
    "completed_table_matches",
    "describe_table",
    "write_validation",
    "strict_json",
]

META_KEY = b"linterp"


def write_table(table, target: str | Path) -> Path:
    """Write a pyarrow Table atomically."""
    import pyarrow.parquet as pq

    target = Path(target)
    with atomic_path(target) as tmp:
        pq.write_table(table, tmp)
    return target


def tune_columns(result) -> dict[str, np.ndarray]:
    """The results table of a :class:`~linterp.tuning.montecarlo.TuneResult`, column by column
    (:meth:`~linterp.tuning.montecarlo.TuneResult.table_columns`)."""
    return result.table_columns()


_STRING_COLUMNS = ("status", "v_law", "controller", "scenario")


def tune_frame(result):
    """The results table as a pandas DataFrame (:meth:`TuneResult.to_pandas`)."""
    return result.to_pandas()


def tune_table(result):
    """The results table as a pyarrow Table with the linterp metadata attached."""
    return tune_columns_table(tune_columns(result), tune_metadata(result))


def tune_columns_table(cols: dict[str, np.ndarray], meta: dict):
    """A pyarrow Table of results-table columns (:func:`~linterp.tuning.montecarlo.
    table_columns`) with ``meta`` as its linterp metadata: the one conversion every
    results table goes through, whole or one row group at a time (no pandas)."""
    from .. import _arrow

    blob = json.dumps(with_versions(meta), sort_keys=True).encode()
    return _arrow.table(cols, strings=_STRING_COLUMNS, metadata={META_KEY: blob})


def columns_table(cols: dict, meta: dict):
    """A pyarrow Table of named columns (object arrays as strings), ``meta`` attached
    (built from the numpy buffers, :mod:`linterp._arrow`: no pandas)."""
    from .. import _arrow

    cols = {k: np.asarray(v) for k, v in cols.items()}
    strings = [k for k, v in cols.items() if v.dtype == object]
    meta_json = json.dumps(with_versions(meta), sort_keys=True, default=_json_default).encode()
    return _arrow.table(cols, strings=strings, metadata={META_KEY: meta_json})


def write_columns(cols: dict, meta: dict, target: str | Path) -> Path:
    """Write named columns with ``meta`` as one Parquet file, atomically."""
    return write_table(columns_table(cols, meta), target)


def write_history(cols: dict, meta: dict, target: str | Path) -> Path:
    """Write a search history (:func:`linterp.tuning.search.history_columns`)."""
    return write_columns(cols, {**meta, "table": "history"}, target)


def history_of_table(path: str | Path, draw_columns: list[str], gain_columns: list[str]) -> dict:
    """The random search's history, read from its results table: candidate = sim, in
    order, one batch (the draws do not depend on the costs), best cost so far."""
    from .. import _arrow

    table = _arrow.read_parquet(path, columns=["sim", *draw_columns, *gain_columns, "cost"])
    meta = json.loads(table.schema.metadata[META_KEY])
    return history_columns_of(table, meta["seed"], draw_columns, gain_columns)


def history_columns_of(table, seed: int, draw_columns, gain_columns, best_before=None) -> dict:
    """The random-search history columns of (a row group of) a results table: see
    :func:`history_of_table`. ``best_before`` is the best cost of the rows before it."""
    from .. import _arrow

    sim = _arrow.to_numpy(table.column("sim"))
    cost = _arrow.to_numpy(table.column("cost"))
    cols: dict = {
        "method": np.full(sim.size, "random", dtype=object),
        "seed": np.full(sim.size, seed, dtype=np.int64),
        "candidate": sim.astype(np.int64),
        "batch": np.zeros(sim.size, dtype=np.int64),
        "n_sims": sim.astype(np.int64) + 1,
    }
    for c in [*draw_columns, *gain_columns]:
        cols[c] = _arrow.to_numpy(table.column(c))
    cols["cost"] = cost
    if best_before is None:
        cols["best_so_far"] = np.minimum.accumulate(cost)
    else:  # the same running minimum, carried on: the same operations, in the same order
        cols["best_so_far"] = np.minimum.accumulate(np.concatenate([[best_before], cost]))[1:]
    return cols


def created_time() -> str | None:
    """``SOURCE_DATE_EPOCH`` as UTC ISO 8601, or None: tracked files hold no clock time."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not epoch:
        return None
    try:
        when = datetime.fromtimestamp(int(epoch), timezone.utc)
    except (ValueError, OverflowError, OSError):
        raise LinterpError(
            f"SOURCE_DATE_EPOCH must be an integer number of seconds; got {epoch!r}"
        ) from None
    return when.isoformat(timespec="seconds")


# search methods whose draws go through scipy (optimize._Sobol, optimize._CMA)
_SCIPY_METHODS = ("sobol", "cmaes")


def with_versions(meta: dict) -> dict:
    """``meta`` with ``versions``: the libraries that computed the result
    (:func:`linterp._version.library_versions`), unless the writer already set them.
    The plant comes from the run's config (``config.plant.kind``) or the experiments'
    ``plant``; scipy from a search method that draws with it."""
    if "versions" in meta:
        return meta
    cfg = meta.get("config")
    plant = cfg.get("plant", {}).get("kind") if isinstance(cfg, dict) else meta.get("plant")
    method = meta.get("method") or str(meta.get("draws", "")).removeprefix("method ")
    plant = plant if isinstance(plant, str) else None
    versions = library_versions(plant, scipy=method in _SCIPY_METHODS)
    return {**meta, "versions": versions}


def tune_metadata(result) -> dict:
    """The file's provenance; deterministic: the same run gives the same metadata."""
    return run_metadata(result.spec, result.extra)


def run_metadata(spec, extra: dict) -> dict:
    """The provenance of the run ``spec`` (a RunSpec with its final chunk plan)."""
    meta = {
        "config": spec.config.data,
        "seed": spec.seed,
        "p": spec.p,
        "n": spec.n,
        "v_law": spec.v_law,
        "controller": spec.controller,
        "version": __version__,
        "draws": f"SeedSequence({spec.seed}, spawn_key=({spec.p},)) -> default_rng",
        "chunk_size": spec.plan.chunk_size,
        "jobs": spec.jobs,
        "backend": spec.backend,
        "scenario": spec.scenario.name,
        **extra,
    }
    created = created_time()
    if created is not None:
        meta["created"] = created
    return meta


def write_tune(result, directory: str | Path, filename: str | None = None) -> Path:
    """Write the run's :func:`tune_filename` (or ``filename``) atomically into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    name = filename or tune_filename(result.p, result.v_law, result.controller)
    return write_table(tune_table(result), d / name)


def _open_parquet(path: Path, opener):
    """``opener(path)`` (pq.read_table, pq.ParquetFile) with its failures as one line."""
    try:
        return opener(path)
    except FileNotFoundError:
        raise LinterpError(f"results file '{path}' does not exist") from None
    except Exception as exc:  # pyarrow raises several types for a corrupt file
        raise LinterpError(f"results file '{path}' is not a readable Parquet file: {exc}") from None


def read_tune(path: str | Path, exact_rows: bool = False):
    """(DataFrame, metadata dict) of a tuning results file, checked by
    :func:`check_tune_file` when its name is a tuning table's."""
    import pyarrow.parquet as pq

    path = Path(path)
    table = _open_parquet(path, pq.read_table)
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise LinterpError(f"results file '{path}' has no linterp metadata")
    meta = _tune_metadata(path, raw)
    df = table.to_pandas()
    if TUNE_RE.match(path.name):  # a per-simulation tuning table (not, e.g., candidates)
        check_tune_file(path, df, meta, exact_rows)
    return df, meta


def read_tune_meta(path: str | Path) -> tuple[dict, int, list[str]]:
    """(metadata dict, number of rows, column names) of a tuning results file, read from
    its footer alone (no pandas, no column data); the same errors as :func:`read_tune`."""
    import pyarrow.parquet as pq

    path = Path(path)
    info = _open_parquet(path, pq.ParquetFile)
    schema = info.schema_arrow
    raw = (schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise LinterpError(f"results file '{path}' has no linterp metadata")
    return _tune_metadata(path, raw), info.metadata.num_rows, list(schema.names)


# what a tuning file's metadata must hold, with the type of each value
_META_TYPES = {
    "p": int,
    "n": int,
    "seed": int,
    "v_law": (str, type(None)),  # None for the baselines, which have no V law
    "controller": str,
    "config": dict,
}


_KIND_NAMES = {int: "an integer", (str, type(None)): "a string", str: "a string", dict: "an object"}


def metadata_object(path: Path, raw: bytes) -> dict:
    """A table's linterp metadata, which must be a JSON object, or one line saying why not."""
    try:
        meta = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        raise LinterpError(f"results file '{path}': its linterp metadata is not JSON") from None
    if not isinstance(meta, dict):
        kind = type(meta).__name__
        raise LinterpError(
            f"results file '{path}': its linterp metadata is a {kind}, not an object"
        )
    return meta


def _tune_metadata(path: Path, raw: bytes) -> dict:
    meta = metadata_object(path, raw)
    for key, kind in _META_TYPES.items():
        v = meta.get(key)
        if not isinstance(v, kind) or isinstance(v, bool):
            raise LinterpError(
                f"results file '{path}': metadata key '{key}' must be {_KIND_NAMES[kind]}; "
                f"got {v!r}"
            )
    return meta


def tune_columns_of(meta: dict) -> list[str]:
    """The columns a tuning table with metadata ``meta`` must have."""
    return _expected_columns(meta)


def family_of(meta: dict):
    """The controller family of a results table's metadata: a built-in family by name, or
    LI with a complex root pair when its draw columns say so (``--complex-pair``); None
    for a name that is not built in."""
    from ..core.families import FAMILIES, LI_PAIR

    if meta.get("controller") == "li" and "rho" in (meta.get("draw_columns") or []):
        return LI_PAIR
    return FAMILIES.get(meta.get("controller"))


def _expected_columns(meta: dict) -> list[str]:
    fam = family_of(meta)
    if fam is None:
        return ["sim", "cost", "status"]
    gains = ["k", *(f"K{j + 1}" for j in range(meta["p"]))] if fam.name == "li" else []
    return ["sim", *fam.draw_columns(meta["p"]), *gains, "cost", "status"]


def check_tune_file(path: str | Path, df, meta: dict, exact_rows: bool = False) -> None:
    """Refuse a results table whose name, metadata and columns do not agree.

    The name ``tune_[tag_]p{p}.parquet`` must be the one its metadata (p, v_law,
    controller) gives; the columns must be those of that family and p, the metric
    columns numeric, and there must be at least one row (with ``exact_rows``, exactly
    ``n``: a whole Monte Carlo table, as the report needs).
    """
    import pandas as pd

    path = Path(path)
    m = TUNE_RE.match(path.name)
    if m is not None:
        named = tune_filename(meta["p"], meta["v_law"], meta["controller"])
        if named != path.name:
            raise LinterpError(
                f"results file '{path}': its metadata (p = {meta['p']}, v_law = "
                f"{meta['v_law']}, controller = {meta['controller']}) is that of {named}"
            )
    missing = [c for c in _expected_columns(meta) if c not in df.columns]
    if missing:
        raise LinterpError(f"results file '{path}' lacks column(s) {', '.join(missing)}")
    extra_roots = [c for c in df.columns if c[:1] == "r" and c[1:].isdigit()]
    want = sum(c[:1] == "r" and c[1:].isdigit() for c in _expected_columns(meta))
    if meta["controller"] == "li" and len(extra_roots) != want:
        raise LinterpError(
            f"results file '{path}' has {len(extra_roots)} root columns; p = {meta['p']} "
            f"needs {want}"
        )
    for c in (m for m in METRICS if m in df.columns):
        if not pd.api.types.is_float_dtype(df[c].dtype):
            raise LinterpError(f"results file '{path}': column '{c}' is {df[c].dtype}, not numbers")
    if len(df) == 0 or (exact_rows and len(df) != meta["n"]):
        raise LinterpError(
            f"results file '{path}' has {len(df)} rows; its metadata says n = {meta['n']}"
        )


def write_run(result, target: str | Path, run: int = 0) -> Path:
    """Per-step table of one recorded run (t, x, y, theta, x_ref, y_ref, V, W, e_x, e_y,
    cum_cost) as .parquet or .csv, atomically. V and W are NaN at the last sample, where
    no control is applied."""
    target = Path(target)
    df = result.to_pandas(run)
    if target.suffix.lower() != ".csv":  # Parquet: the run's status in the metadata too
        meta = {
            "Ts": result.Ts,
            "status": str(result.status[run]),
            "diverged_at": int(result.diverged_at[run]),
            "window_start": int(result.window_start[run]),
            "cost": float(result.metrics()["cost"][run]),
        }
        return write_frame(df, meta, target)
    with atomic_path(target) as tmp:
        df.to_csv(tmp, index=False)
    return target


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def write_frame(df, meta: dict, target: str | Path) -> Path:
    """Write a DataFrame with ``meta`` as its linterp metadata (JSON), atomically."""
    import pyarrow as pa

    table = pa.Table.from_pandas(df, preserve_index=False)
    md = dict(table.schema.metadata or {})
    md[META_KEY] = json.dumps(with_versions(meta), sort_keys=True, default=_json_default).encode()
    return write_table(table.replace_schema_metadata(md), target)


def read_frame(path: str | Path):
    """(DataFrame, linterp metadata dict) of a file written by :func:`write_frame`."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(META_KEY)
    return table.to_pandas(), (json.loads(raw) if raw else {})


def best_from_tuning(path: str | Path, columns: list[str]) -> tuple[dict, str] | None:
    """Gains of the minimum-cost ok run of a tuning file, or None if the file is absent.

    Returns ({column: value}, source text naming the file, the sim index and its cost).
    """
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        return None
    try:
        df = pq.read_table(path).to_pandas()
    except Exception as exc:  # pyarrow raises several types for a corrupt file
        raise LinterpError(f"tuning file '{path}' is not a readable Parquet file: {exc}") from None
    missing = [c for c in [*columns, "cost", "status"] if c not in df.columns]
    if missing:
        raise LinterpError(f"tuning file '{path}' lacks columns {missing}")
    ok = df[(df["status"] == "ok") & np.isfinite(df["cost"])]
    if ok.empty:
        raise LinterpError(f"tuning file '{path}' has no run with status ok")
    row = ok.loc[ok["cost"].idxmin()]
    sim = int(row["sim"]) if "sim" in df.columns else int(ok["cost"].idxmin())
    vals = {c: float(row[c]) for c in columns}
    return vals, f"{path} (best of {len(df)} runs: sim {sim}, cost {row['cost']:.4g})"


def completed_table_matches(path: str | Path, identity: dict) -> bool:
    """True if ``path`` is a finished results file of exactly this run (for resume)."""
    path = Path(path)
    if not path.exists():
        return False
    try:  # the footer only: no column is read, no pandas imported
        meta, rows, names = read_tune_meta(path)
    except LinterpError:
        return False
    same = all(meta.get(k) == identity[k] for k in ("seed", "p", "n", "v_law", "controller"))
    return (
        same
        and config_hash(meta.get("config", {})) == config_hash(identity["config"])
        and rows == identity["n"]
        and set(tune_columns_of(meta)) <= set(names)
    )


def describe_table(path: Path) -> str:
    """What an existing results file holds, for the refusal message."""
    try:
        meta, _, _ = read_tune_meta(path)
    except LinterpError:
        return "not a readable results file"
    return f"n = {meta.get('n')}, seed = {meta.get('seed')}, v_law = {meta.get('v_law')}"


def check_new_files(paths, *, overwrite: bool) -> None:
    """Refuse to replace any of ``paths`` without ``overwrite`` (checked before any work)."""
    for path in map(Path, paths):
        if path.exists() and not overwrite:
            raise LinterpError(
                f"results file '{path}' exists; pass `overwrite` to replace it",
                param="overwrite",
            )


def strict_json(value):
    """``value`` with every non-finite float as None: strict JSON (RFC 8259) has no NaN or
    Infinity. In a validation summary a null cost is +inf, a run that diverged."""
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    return value


def write_validation(summary: dict, table, out: str | Path) -> Path:
    """``validate_{label}.parquet`` (per scenario) and ``.json`` (summary) in ``out``;
    returns the JSON path."""
    from .._files import staged_dir

    stem = validation_stem(summary["label"])
    with staged_dir(out) as stage:  # the table and its summary, or neither
        write_frame(table, summary, stage / f"{stem}.parquet")
        with atomic_path(stage / f"{stem}.json") as tmp:
            tmp.write_text(json.dumps(strict_json(summary), indent=2, sort_keys=True,
                                      allow_nan=False) + "\n")  # fmt: skip
    return Path(out) / f"{stem}.json"
