"""Gains and settings of an exported controller as JSON, TOML or ROS 2 parameter YAML.

One flat mapping (:func:`parameters`) written by three small emitters, so no YAML or TOML
library is needed at run time. The YAML file has the ROS 2 parameter layout
``node_name: {ros__parameters: {...}}``; its floats always carry a decimal point and a
signed exponent (``1.0e-09``), which both YAML 1.1 (PyYAML) and ROS 2's rcl parser read
as doubles.
"""

from __future__ import annotations

import json
import math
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
_QUALIFIED = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")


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
        out |= _roots(spec.draws)
    out |= {k: float(v) for k, v in spec.gains.items()}
    out |= {"source": spec.source, "sim": spec.sim, "cost": spec.cost, "cost_is": spec.cost_label}
    out |= {"table_linterp_version": spec.version, "linterp_version": version}
    return out | units(out)


def _roots(draws: dict) -> dict:
    """The roots of eq. (22): ``roots`` when all are real; with a complex-conjugate pair
    ρe^{±iφ}, the real ones as ``roots`` and the pair as ``pair_rho``, ``pair_phi``."""
    real = [float(v) for k, v in draws.items() if k[:1] == "r" and k[1:].isdigit()]
    out: dict = {"roots": real}
    if "rho" in draws:
        out |= {"pair_rho": float(draws["rho"]), "pair_phi": float(draws["phi"])}
    return out


# the unit of every parameter that has one (SI); a name absent here is dimensionless
_UNITS = {"Ts": "s", "hold_delta": "m", "limits": "m/s, rad/s", "pair_phi": "rad",
          "cost": "m^2", "k_p": "1/s", "k_a": "1/s", "K_x": "1/s", "K_y": "1/m^2",
          "K_theta": "1/m", "clamp": "rad", "gate": "m"}  # fmt: skip


def units(params: dict) -> dict:
    """``{name}_unit`` for every parameter with a unit: Ts in s, K_j in s^-j (the j-th
    integrator sums j times per Ts), the limits in m/s and rad/s, δ in m."""
    out = {}
    for k in params:
        if k in _UNITS:
            out[f"{k}_unit"] = _UNITS[k]
        elif k[:1] == "K" and k[1:].isdigit():
            out[f"{k}_unit"] = f"s^-{k[1:]}"
    return out


def _strict(v):
    """NaN and infinities as null: strict JSON parsers refuse NaN and Infinity."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_strict(x) for x in v]
    return v


def to_json(params: dict) -> str:
    """Strict JSON (RFC 8259): a non-finite number is written as null."""
    return json.dumps({k: _strict(v) for k, v in params.items()}, indent=2, allow_nan=False) + "\n"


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
    """The key of a ROS 2 parameter file: a node name (letters, digits and underscores,
    not starting with a digit), optionally under namespaces (``/ns/node``), or a
    wildcard: ``/**`` (every node) or ``/**/node``."""
    ok = isinstance(node_name, str) and (
        _KEY.match(node_name)
        or _QUALIFIED.match(node_name)
        or node_name == "/**"
        or (node_name.startswith("/**/") and _KEY.match(node_name[4:]))
    )
    if not ok:
        raise LinterpError(
            "node_name must be letters, digits and '_', not starting with a digit (a ROS 2 "
            f"node name), under namespaces as /ns/node, or /** or /**/node; got {node_name!r}",
            param="node_name",
        )
    return node_name
