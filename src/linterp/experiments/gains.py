"""Which tuning the Sec. 5 experiments take their gains from (``experiment --gains``)."""

from __future__ import annotations

from pathlib import Path

from ..errors import LinterpError
from ..io.names import robust_candidates
from ..report.robust import export_best_gains

__all__ = ["check_robust_labels", "gains_directory", "gains_file_overrides", "robust_gains_set"]

# the robust candidates table each Sec. 5 label takes its gains from (io.names.ROBUST_STEMS)
_ROBUST_STEM_OF = {"C1": "li_p0", "C2": "li_p1", "C3": "li_p2", "C4": "vfo_p0", "C5": "kanayama_p0"}
# the sets whose robust gains ``--gains robust`` takes, in order of preference: the packaged
# `robust`, then `robust-v1` (the former `robust`, which `make robust` tunes on)
ROBUST_GAIN_SETS = ("robust", "robust-v1")


def robust_gains_set(results: Path | None) -> str:
    """The scenario set of ``--gains robust``: the first of :data:`ROBUST_GAIN_SETS` with a
    candidates table in ``RESULTS/robust`` (``robust`` when there is none, for the message)."""
    base = (Path(results) if results is not None else Path("results")) / "robust"
    for name in ROBUST_GAIN_SETS:
        if any(f.is_file() for f in robust_candidates(base, name)):
            return name
    return ROBUST_GAIN_SETS[0]


def check_robust_labels(labels, results: Path | None, scenario_set: str = "robust") -> None:
    """``--gains robust`` runs only controllers that have robust gains: a label whose
    candidates table is missing is refused (it would silently run with the config's
    hand-set gains), naming the table and the command that makes it."""
    base = (Path(results) if results is not None else Path("results")) / "robust"
    missing = {
        lab: base / f"tune_{scenario_set}_{_ROBUST_STEM_OF[lab]}_candidates.parquet"
        for lab in labels
        if not (base / f"tune_{scenario_set}_{_ROBUST_STEM_OF[lab]}_candidates.parquet").is_file()
    }
    if missing:
        names = ", ".join(f"{lab} ({path.name})" for lab, path in missing.items())
        raise LinterpError(
            f"gains robust: no robust gains for {names} in '{base}'; tune them with 'linterp "
            f"robust --scenario-set {scenario_set}', or leave them out with --controllers",
            param="gains",
        )


def gains_directory(gains: str, results: Path | None, scenario_set: str = "robust") -> Path:
    """The tuning-files directory of ``linterp experiment --gains``: ``table1`` is
    ``results`` (default results/); ``robust`` exports the best cvar:0.9 row of each
    ``RESULTS/robust/tune_{set}_*_candidates.parquet`` to ``RESULTS/robust/gains``; any
    other value must be a directory of tune files."""
    base = Path(results) if results is not None else Path("results")
    if gains == "table1":
        return base
    if gains == "robust":
        files = robust_candidates(base / "robust", scenario_set)
        present = [f for f in files if f.is_file()]
        if not present:
            raise LinterpError(
                f"gains robust: no {base / 'robust'}/tune_{scenario_set}_*_candidates.parquet; "
                f"run 'linterp robust --scenario-set {scenario_set} --out {base / 'robust'}' first",
                param="gains",
            )
        for f in present:
            export_best_gains(f, base / "robust" / "gains")
        return base / "robust" / "gains"
    if not Path(gains).is_dir():
        raise LinterpError(
            f"gains must be table1, robust or a directory of tune files; got {gains!r}",
            param="gains",
        )
    return Path(gains)


def gains_file_overrides(path: str | Path) -> list[str]:
    """``key=value`` overrides from a gains file: a TOML file whose ``[gains.C1]`` …
    ``[gains.C5]`` tables have the config's form (roots for C1–C3, k_p/k_a, K_x/K_y/K_theta
    for C4, C5); the experiments then use exactly these gains (``use_tuning = false``).
    The values are validated with the rest of the config."""
    import json

    from ..scenario.config import tomllib  # the standard library's, or tomli before 3.11

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise LinterpError(f"gains file '{path}' cannot be read: {exc}", param="gains") from None
    table = data.get("gains")
    if not isinstance(table, dict) or not table or set(data) != {"gains"}:
        raise LinterpError(
            f"gains file '{path}' must hold only [gains.C1] … [gains.C5] tables", param="gains"
        )
    sets = ["experiments.use_tuning=false"]
    for label, keys in table.items():
        if not isinstance(keys, dict):
            raise LinterpError(f"gains file '{path}': gains.{label} must be a table", param="gains")
        sets += [f"gains.{label}.{k}={json.dumps(v)}" for k, v in keys.items()]
    return sets
