"""The name of every file linterp writes or looks for, in one place.

Tuning tables never overlap under a glob: ``tune_li_{v_law}_p{p}.parquet`` for the LI
controller (``tune_li_lsq_p2.parquet``, ``tune_li_paper_p2.parquet``) and
``tune_{controller}_p{p}.parquet`` for the others (``tune_vfo_p0.parquet``). A search
other than the paper's random draws adds ``_{method}`` (and ``_pair`` for a complex root
pair); every search writes a history table beside its results, ``{stem}_history.parquet``.

Robust tuning writes three tables per p, ``tune_{set}_{controller}_p{p}[_{antiwindup}]
[_{method}][_pair]_{matrix,candidates,history}.parquet``; held-out validation writes
``validate_{label}.parquet`` and ``.json``. A run's checkpoint lives in the directory
named after its table without the suffix (``tune_li_lsq_p2/``): ``manifest.json`` and
``part-NNNNN.parquet``.

A Sec. 5 experiment writes, per controller label, ``{experiment}_{label}.parquet``
(``square_C1.parquet``), for the disturbance seeds ``{experiment}_metrics.parquet`` and
``{experiment}_band.parquet``, its figure ``{experiment}.png`` and, over every experiment
of a directory, ``summary.md``; each circle run alone goes to ``circle-r{r}/``. The robust
summary is ``summary.md`` too, beside ``robust_validation.png``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from ..errors import LinterpError

__all__ = [
    "EXPERIMENT_SUMMARY",
    "MANIFEST",
    "NAME_MAX",
    "ROBUST_STEMS",
    "ROBUST_TABLES",
    "TUNE_RE",
    "antiwindup_tag",
    "ROBUST_SUMMARY",
    "ROBUST_VALIDATION_FIGURE",
    "check_label",
    "checkpoint_dir",
    "experiment_band",
    "experiment_figure_name",
    "experiment_metrics",
    "experiment_run",
    "experiment_runs_glob",
    "find_tune_files",
    "history_path",
    "history_paths",
    "part_name",
    "robust_candidates",
    "robust_candidates_glob",
    "robust_stem",
    "robust_table",
    "search_stem",
    "single_circle_dir",
    "single_circle_glob",
    "tune_filename",
    "tune_tag",
    "validation_glob",
    "validation_stem",
]

TUNE_RE = re.compile(r"^tune_(?P<tag>[a-z][a-z0-9-]*(?:_[a-z][a-z0-9-]*)?)_p(?P<p>\d+)\.parquet$")

# the three tables of a robust tuning run, in the order they are written
ROBUST_TABLES = ("matrix", "candidates", "history")
# the controllers of the Sec. 5 experiments, as robust tuning names them
ROBUST_STEMS = ("li_p0", "li_p1", "li_p2", "vfo_p0", "kanayama_p0")
MANIFEST = "manifest.json"
# the summaries read back from the files of a directory, and the robust report's figure
EXPERIMENT_SUMMARY = "summary.md"
ROBUST_SUMMARY = "summary.md"
ROBUST_VALIDATION_FIGURE = "robust_validation.png"
# the longest file name most file systems allow (ext4, xfs, btrfs, tmpfs: 255 bytes)
NAME_MAX = 255


def tune_tag(v_law: str | None = "lsq", controller: str = "li") -> str:
    """The part of a results file name before ``_p{p}``: ``li_lsq``, ``li_paper``, ``vfo``."""
    if controller == "li":
        return f"li_{v_law or 'lsq'}"
    return controller


def tune_filename(p: int, v_law: str | None = "lsq", controller: str = "li") -> str:
    """``tune_li_{v_law}_p{p}.parquet`` for the LI controller, ``tune_{controller}_p{p}.parquet``
    for the others: ``tune_li_lsq_p2.parquet``, ``tune_li_paper_p2.parquet``,
    ``tune_vfo_p0.parquet``. No glob of one kind matches another (``tune_li_lsq_p*``
    never matches a ``paper`` file)."""
    return f"tune_{tune_tag(v_law, controller)}_p{p}.parquet"


def find_tune_files(
    directory: str | Path, v_law: str | None = "lsq", controller: str = "li"
) -> dict[int, Path]:
    """{p: path} of the results files of one controller and V law in ``directory``."""
    out = {}
    d = Path(directory)
    if not os.path.isdir(d):  # False for any failure, a name too long included
        return out
    tag = tune_tag(v_law, controller)
    for f in sorted(d.iterdir()):
        m = TUNE_RE.match(f.name)
        if m and m.group("tag") == tag:
            out[int(m.group("p"))] = f
    return dict(sorted(out.items()))


def _method_suffix(method: str, pair: bool) -> str:
    return ("" if method == "random" else f"_{method}") + ("_pair" if pair else "")


def search_stem(p: int, v_law: str | None, controller: str, method: str = "random",
                pair: bool = False) -> str:  # fmt: skip
    """The name of a search's files without ``.parquet``: ``tune_li_lsq_p2`` for the
    paper's random search (its table is :func:`tune_filename`), ``tune_li_lsq_p2_cmaes``,
    ``tune_li_lsq_p2_tpe_pair`` (a complex root pair) for the others. Only the random
    search's table matches the pattern the report reads as Table 1."""
    return f"tune_{tune_tag(v_law, controller)}_p{p}" + _method_suffix(method, pair)


def history_path(table: str | Path) -> Path:
    """The history table beside a results table or stem: ``{stem}_history.parquet``."""
    table = Path(table)
    stem = table.stem if table.suffix == ".parquet" else table.name
    return table.with_name(f"{stem}_history.parquet")


def history_paths(results: str | Path, v_law: str | None, ps) -> list[Path]:
    """The history tables of the LI runs of these p in ``results``, every method's."""
    stems = [f"tune_{tune_tag(v_law, 'li')}_p{p}" for p in ps]
    return sorted(f for s in stems for f in Path(results).glob(f"{s}*_history.parquet"))


def antiwindup_tag(text: str | None) -> str:
    """The file-name tag of an anti-windup setting: ``""`` for none, ``_conditional``,
    ``_clamp05`` for ``clamp:0.5``, ``_backcalc05`` …"""
    t = (text or "none").strip().lower()
    if t.partition(":")[0] == "none":
        return ""
    return "_" + t.replace(":", "").replace(".", "")


def robust_stem(scenario_set: str, controller: str, p: int, antiwindup: str | None = None,
                method: str = "random", pair: bool = False) -> str:  # fmt: skip
    """``tune_{set}_{controller}_p{p}[_{antiwindup}][_{method}][_pair]``: the stem of a
    robust tuning run's three tables (:func:`robust_table`)."""
    tag = antiwindup_tag(antiwindup)
    return f"tune_{scenario_set}_{controller}_p{p}{tag}" + _method_suffix(method, pair)


def robust_table(stem: str | Path, table: str) -> Path:
    """``{stem}_{table}.parquet``, ``table`` one of :data:`ROBUST_TABLES`."""
    if table not in ROBUST_TABLES:
        raise LinterpError(f"table must be one of {', '.join(ROBUST_TABLES)}; got {table!r}")
    stem = Path(stem)
    return stem.with_name(f"{stem.name}_{table}.parquet")


def robust_candidates_glob() -> str:
    """The glob of every robust candidates table in a directory."""
    return "tune_*_candidates.parquet"


def robust_candidates(directory: str | Path, scenario_set: str) -> list[Path]:
    """The candidates tables of the Sec. 5 controllers (:data:`ROBUST_STEMS`) tuned on
    ``scenario_set`` with the paper's random draws and no anti-windup."""
    return [Path(directory) / f"tune_{scenario_set}_{s}_candidates.parquet" for s in ROBUST_STEMS]


def validation_stem(label: str) -> str:
    """``validate_{label}``: the stem of a validation's ``.parquet`` and ``.json``."""
    return f"validate_{label}"


def validation_glob() -> str:
    """The glob of every validation summary in a directory."""
    return "validate_*.json"


def check_label(label: str, default: str | None = None) -> None:
    """A validation label names validate_{label}.parquet/.json: a plain file name that
    fits. ``default``: the gains file's stem, named in the message when it is the label."""
    what = f"label {label!r}" + ("" if label != default else " (the gains file's name)")
    if not label or label in (".", "..") or "/" in label or not label.isprintable():
        raise LinterpError(
            f"{what!s:.60} must be a plain file name of printable characters", param="label"
        )
    size = len(f"{validation_stem(label)}.parquet".encode())
    if size > NAME_MAX:
        raise LinterpError(
            f"label is too long: validate_{{label}}.parquet would be a {size}-byte file name, "
            f"at most {NAME_MAX}",
            param="label",
        )


def checkpoint_dir(table: str | Path) -> Path:
    """The checkpoint directory of a results table: its path without ``.parquet``."""
    return Path(table).with_suffix("")


def part_name(index: int) -> str:
    """The file of checkpoint part ``index``: ``part-NNNNN.parquet``."""
    return f"part-{index:05d}.parquet"


def experiment_run(experiment: str, label: str) -> str:
    """``{experiment}_{label}.parquet``: one controller's time series (``square_C1.parquet``)."""
    return f"{experiment}_{label}.parquet"


def experiment_runs_glob(experiment: str = "*", labels: str = "C*") -> str:
    """The glob of an experiment's per-controller files (``circles_C*.parquet``); the
    defaults match every experiment's."""
    return experiment_run(experiment, labels)


def experiment_metrics(experiment: str) -> str:
    """``{experiment}_metrics.parquet``: one row per (controller, seed) of a seeded run."""
    return f"{experiment}_metrics.parquet"


def experiment_band(experiment: str) -> str:
    """``{experiment}_band.parquet``: the seeds' quantiles over time, for the figure."""
    return f"{experiment}_band.parquet"


def experiment_figure_name(experiment: str, fmt: str = "png") -> str:
    """``{experiment}.{fmt}``: the figure of one experiment (png, svg or pdf)."""
    return f"{experiment}.{fmt}"


def single_circle_dir(radius: float) -> str:
    """``circle-r{r}``: the directory of one Sec. 5.3 circle run alone (``circle-r1.5``)."""
    return f"circle-r{radius:g}"


def single_circle_glob() -> str:
    """The glob of every :func:`single_circle_dir` in a directory."""
    return "circle-r*"
