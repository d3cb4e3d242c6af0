"""Gains and settings of an exported controller as JSON, TOML or ROS 2 parameter YAML.

One flat mapping (:func:`parameters`) written by three small emitters, so no YAML or TOML
library is needed at run time. The YAML file has the ROS 2 parameter layout
``node_name: {ros__parameters: {...}}``; its floats always carry a decimal point and a
signed exponent (``1.0e-09``), which both YAML 1.1 (PyYAML) and ROS 2's rcl parser read
as doubles.
"""

from __future__ import annotations

import json
import re

from linterp.errors import LinterpError

__all__ = [
    "parameters",
    "to_json",
    "to_toml",
    "to_yaml",
    "describe_settings",
    "check_node_name",
    "PARAM_LANGS",
]

PARAM_LANGS = ("json", "toml", "yaml")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def describe_settings(spec) -> str:
    """One line of the settings baked into the export, for comments and messages."""
    out = [f"Ts = {spec.Ts!r} s"]
    if spec.kind == "li":
        aw = spec.options.get("antiwindup", "none") if spec.p else "none"
        out = [f"p = {spec.p}", f"V law {spec.v_law}", f"theta_ref0 {spec.theta_ref0}",
               f"anti-windup {aw}", *out]  # fmt: skip
        for k in ("limits", "clamp", "gate"):
            if k in spec.options:
                out.append(f"{k} {spec.options[k]!r}")
        if spec.options.get("saturate_output"):
            out.append("saturate_output")
        out.append(f"hold delta = {spec.hold_delta!r} m")
    return ", ".join(out)


def parameters(spec, version: str) -> dict:
    """The flat mapping of an export: family, gains, settings and provenance (SI units)."""
    out: dict = {"controller": spec.kind, "Ts": spec.Ts}
    if spec.kind == "li":
        aw = spec.options.get("antiwindup", "none") if spec.p else "none"
        out |= {"p": spec.p, "v_law": spec.v_law, "theta_ref0": spec.theta_ref0}
        out |= {"antiwindup": aw, "saturate_output": bool(spec.options.get("saturate_output"))}
        if "limits" in spec.options:
            out["limits"] = [float(v) for v in spec.options["limits"]]
        for k in ("clamp", "gate"):
            if k in spec.options:
                out[k] = float(spec.options[k])
        # the stand-still hold: fraction η of the reference's largest step, δ in m
        if spec.hold is not None:
            out |= {"hold": spec.hold, "hold_delta": spec.hold_delta}
        out["roots"] = [float(v) for v in spec.draws.values()]
    out |= {k: float(v) for k, v in spec.gains.items()}
    out |= {"source": spec.source, "sim": spec.sim, "cost": spec.cost, "cost_is": spec.cost_label}
    out |= {"table_linterp_version": spec.version, "linterp_version": version}
    return out


def to_json(params: dict) -> str:
    return json.dumps(params, indent=2) + "\n"


def _scalar(v, yaml: bool) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        text = repr(v)
        if text in ("inf", "-inf", "nan"):
            return {"inf": ".inf", "-inf": "-.inf", "nan": ".nan"}[text] if yaml else text
        if yaml:  # YAML 1.1 floats need a '.' and a signed exponent
            mant, _, exp = text.partition("e")
            mant = mant if "." in mant else mant + ".0"
            text = mant + (f"e{'' if exp[0] in '+-' else '+'}{exp}" if exp else "")
        return text
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic and YAML double-quoted string
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x, yaml) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as a parameter")


def to_toml(params: dict) -> str:
    return "".join(f"{k} = {_scalar(v, False)}\n" for k, v in params.items())


def to_yaml(params: dict, node_name: str) -> str:
    """ROS 2 parameter file: ``node_name:`` / ``ros__parameters:`` / one key per line."""
    lines = [f"{node_name}:", "  ros__parameters:"]
    lines += [f"    {k}: {_scalar(v, True)}" for k, v in params.items()]
    return "\n".join(lines) + "\n"


def check_node_name(node_name: str) -> str:
    """ROS 2 node names: letters, digits and underscores, not starting with a digit."""
    if not isinstance(node_name, str) or not _KEY.match(node_name):
        raise LinterpError(
            f"node_name must be letters, digits and '_', not starting with a digit; got {node_name!r}"
        )
    return node_name
