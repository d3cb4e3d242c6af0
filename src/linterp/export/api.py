"""``export``: what ``linterp export`` does, as a keyword-only function."""

from __future__ import annotations

from pathlib import Path

from ..errors import LinterpError

__all__ = ["export"]


def export(
    *,
    table: str | Path,
    out: str | Path = "export",
    sim: int | None = None,
    best: bool = False,
    lang: str = "c",
    precision: str | None = None,
    antiwindup: str | None = None,
    limits: tuple[float, float] | None = None,
    clamp: float | None = None,
    gate: float | None = None,
    saturate_output: bool | None = None,
    node_name: str | None = None,
    check: bool = False,
    overwrite: bool = False,
):
    """Export row ``sim`` (default the best) of a tuning table: C99 code with golden
    vectors (``lang="c"``), or its gains alone (json, toml, yaml); the anti-windup
    settings (our extension) are baked into the C. ``saturate_output`` None (the default)
    clips the LI command to ``limits``, default the tuned plant's (:func:`~linterp.export.
    spec.plant_limits`); False exports the unclipped command. With ``check`` the golden test is
    compiled and run (needs a C compiler). Returns the
    :class:`~linterp.export.ExportResult` and the test's completed process (or None)."""
    from . import export_controller

    if check and lang != "c":
        raise LinterpError("check needs `lang` c", param="check")
    options = {"antiwindup": antiwindup, "limits": limits, "clamp": clamp, "gate": gate,
               "saturate_output": saturate_output}  # fmt: skip
    res = export_controller(table, out_dir=out, sim=sim, best=True if best else None, lang=lang,
                            precision=precision, options=options, node_name=node_name,
                            overwrite=overwrite)  # fmt: skip
    proc = None
    if check:
        from .native import run_golden_test

        proc = run_golden_test(out, res.spec, res.precision)
    return res, proc
