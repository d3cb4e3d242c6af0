"""Export a tuned controller: embedded C with golden vectors, or its parameters alone.

:func:`export_controller` takes one row of a tuning table (``linterp tune``) and writes

* ``lang="c"``: the controller that linterp's compiled closed loop runs, copied byte for
  byte — ``lt_real.h`` and ``linterp_li.{h,c}`` (``linterp_baselines.{h,c}`` for the VFO
  and Kanayama tables): C99, no heap, no globals, ``<math.h>`` only — and the tuned row
  as ``linterp_params.h``, plus ``golden.csv`` (linterp's Python closed loop on the
  table's scenario), ``test_golden.c`` (replays it through the C step), ``bench.c``, a
  ``Makefile`` (float: ``-DLINTERP_FLOAT``) and a ``README.md``;
* ``lang="json"|"toml"|"yaml"``: the gains and settings alone (YAML as a ROS 2
  parameter file).

Every file is written atomically (temporary file in the destination, then renamed) with
the permissions of the umask, so an interrupted export never leaves half a file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from linterp.errors import LinterpError

__all__ = ["export_controller", "ExportResult", "LANGS", "PRECISIONS"]

LANGS = ("c", "json", "toml", "yaml")
PRECISIONS = ("double", "float")


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_controller` wrote."""

    spec: object  # linterp.export.spec.ExportSpec
    lang: str
    precision: str
    files: tuple  # paths, in writing order
    golden: object | None = None  # linterp.export.golden.Golden for lang="c"
    warnings: tuple = ()  # one line each, for the user (the CLI prints them)


PAPER_FLOAT_WARNING = (
    "the 'paper' V law divides by sin(alpha') and loses its digits in float near "
    "alpha' = 0 (a float build of results/tune_li_paper_p2.parquet fails its golden test and "
    "leaves the double path by metres in closed loop); prefer --precision double or the lsq law"
)


def export_warnings(spec, lang: str, precision: str) -> tuple:
    """Known numerical limits of an export, as one-line warnings."""
    if lang == "c" and precision == "float" and spec.kind == "li" and spec.v_law == "paper":
        return (PAPER_FLOAT_WARNING,)
    return ()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(target: Path, content: str | bytes, mode: int) -> Path:
    """Write text (UTF-8) or bytes (unchanged) to target through a temporary file renamed
    over it (permissions ``mode``)."""
    from linterp._files import atomic_path

    with atomic_path(target) as tmp:
        if isinstance(content, bytes):
            tmp.write_bytes(content)
        else:
            tmp.write_text(content, encoding="utf-8")
        os.chmod(tmp, mode)  # mkstemp makes 0600; a normal file gets 0666 & ~umask
    return target


def _check(lang: str, precision: str | None) -> str:
    """The precision of the export (double unless given); refused for a parameter file."""
    if lang not in LANGS:
        raise LinterpError(f"lang must be one of {', '.join(LANGS)}; got {lang!r}", param="lang")
    if precision is not None and lang != "c":
        raise LinterpError(
            f"precision applies to lang c only (a parameter file holds doubles); got lang {lang}",
            param="precision",
        )
    precision = precision or "double"
    if precision not in PRECISIONS:
        raise LinterpError(
            f"precision must be one of {', '.join(PRECISIONS)}; got {precision!r}",
            param="precision",
        )
    return precision


def _check_out(out: Path, overwrite: bool) -> None:
    """A non-empty output directory is someone's: refused unless ``overwrite``."""
    from linterp._files import ensure_writable_file

    if out.is_dir():
        if not overwrite and any(out.iterdir()):
            raise LinterpError(
                f"out '{out}' is not empty; pass `overwrite` to write the export's files "
                "into it (its other files are kept)",
                param="out",
            )
    elif out.exists():
        raise LinterpError(f"out '{out}' exists and is not a directory", param="out")
    else:
        ensure_writable_file(out, "out")  # its parent must exist and be writable


def _refuse_c(spec, lang: str) -> None:
    """One line for a family whose law has no C step (its parameters still export)."""
    from linterp.export.trackers import PARAMS_ONLY

    if lang == "c" and spec.kind in PARAMS_ONLY:
        raise LinterpError(PARAMS_ONLY[spec.kind])


def render(spec, lang: str, precision: str = "double", node_name: str | None = None):
    """({file name: text or bytes}, golden or None) of an export, without writing anything."""
    from linterp import __version__
    from linterp.export import params as P

    if lang != "c":
        values = P.parameters(spec, __version__)
        name = f"{spec.stem}.{lang}"
        if lang == "json":
            return {name: P.to_json(values)}, None
        if lang == "toml":
            return {name: P.to_toml(values)}, None
        return {name: P.to_yaml(values, P.check_node_name(node_name or spec.stem))}, None
    from linterp.export.c import TOLERANCE, generate_c
    from linterp.export.golden import golden_trace
    from linterp.export.readme import readme

    golden = golden_trace(spec)
    files = generate_c(spec, precision, __version__, golden.n_steps)
    files["golden.csv"] = golden.to_csv()
    files["README.md"] = readme(spec, precision, __version__, golden, TOLERANCE)
    return files, golden


def export_controller(
    table_path: str | Path,
    *,
    out_dir: str | Path,
    sim: int | None = None,
    best: bool | None = None,
    lang: str = "c",
    precision: str | None = None,
    options: dict | None = None,
    node_name: str | None = None,
    overwrite: bool = True,
) -> ExportResult:
    """Export row ``sim`` (default: the minimum-cost row) of a tuning table.

    Parameters
    ----------
    table_path : a ``tune_*.parquet`` file written by ``linterp tune`` (li, vfo, kanayama).
    out_dir : directory to write into (created if needed).
    sim, best : the row: ``sim=N`` for that simulation, else (``best`` None or True) the
        minimum-cost one; ``sim`` with ``best=True`` is an error.
    lang : "c" (code, golden vectors, test, Makefile, README) or "json" | "toml" | "yaml".
    precision : "double" (the default) or "float"; C only.
    options : anti-windup keywords of LinearInterpolation to bake in (li only): antiwindup,
        limits, clamp, gate, saturate_output. Default none: the tuned controller itself.
    node_name : ROS 2 node name of the YAML file (default: the file stem).
    overwrite : write into a directory that already holds files (only the export's own
        files are replaced); False refuses a non-empty ``out_dir`` (``linterp export``
        without ``--overwrite``).
    """
    from linterp._files import staged_dir
    from linterp.export.spec import load_spec

    precision = _check(lang, precision)
    if node_name is not None and lang != "yaml":
        raise LinterpError(
            f"node_name applies to lang='yaml' only; got lang={lang!r}", param="node_name"
        )
    spec = load_spec(table_path, sim=sim, best=best, options=options)
    _refuse_c(spec, lang)
    _check_out(Path(out_dir), overwrite)
    files, golden = render(spec, lang, precision, node_name)
    mode = 0o666 & ~_umask()
    with staged_dir(out_dir, "out") as stage:  # all the files, or none of them
        for name, text in files.items():
            write_atomic(stage / name, text, mode)
    written = tuple(Path(out_dir) / name for name in files)
    return ExportResult(
        spec=spec, lang=lang, precision=precision, files=written, golden=golden,
        warnings=export_warnings(spec, lang, precision),
    )  # fmt: skip
