"""The configuration schema: every key a config file may hold, declared once, as data.

A configuration is a nested table (``[trajectory]``, ``[plant]``, ``[tuning]`` …). Every
key is a dotted name with its type, range, default and a one-line doc (a :class:`Field`).
:func:`build_schema` composes the schema from the parts that exist — the scenario keys,
the keys of every plant kind, the sampling ranges of the controller families it is
given, and the Sec. 5 experiments — so which keys are valid never depends on which
modules happen to be imported: every command validates a file against the same schema.

Keys marked with ``kinds`` apply only when the section's ``kind`` is one of them (the
pioneer plant has ``substeps``, the kinematic one has not); setting such a key for
another kind is an error, so a typo never passes silently as "ignored".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from ..core.controllers import V_LAWS
from ..core.families import FAMILIES, ControllerFamily
from ..errors import LinterpError
from ..plants import PLANTS

__all__ = ["Field", "Schema", "build_schema", "default_schema"]

_TYPE_NAMES = {"float": "a number", "int": "an integer", "bool": "true/false", "str": "a string"}


@dataclass(frozen=True)
class Field:
    """One configuration key.

    type : "float", "int", "bool", "str", or ("float", n) / ("int", n) for a list of n.
    low, high : inclusive bounds unless ``low_open`` / ``high_open``; None = unbounded.
    choices : allowed values for a "str" key.
    default : the value when the key is absent; ``None`` means "absent" (the consumer's
        own default applies, and the key is left out of the resolved config).
    kinds : the values of the section's ``kind`` key for which this key is meaningful.
    """

    type: str | tuple[str, int]
    default: Any = None
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    kinds: tuple[str, ...] | None = None

    def describe(self) -> str:
        """The allowed values in words, for error messages and the schema table."""
        base, length = (self.type, None) if isinstance(self.type, str) else self.type
        what = _TYPE_NAMES[base]
        if length is not None:
            what = f"a list of {length} {'numbers' if base == 'float' else base + 's'}"
        if self.choices:
            return f"one of {', '.join(repr(c) for c in self.choices)}"
        if self.low is None and self.high is None:
            return what
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        lb = "(" if (self.low_open or self.low is None) else "["
        rb = ")" if (self.high_open or self.high is None) else "]"
        return f"{what} in {lb}{lo}, {hi}{rb}"

    def check(self, key: str, value: Any) -> Any:
        """Return the value normalised (int → float, list → tuple) or raise."""
        base, length = (self.type, None) if isinstance(self.type, str) else self.type
        if length is None:
            return self._scalar(key, base, value)
        if not isinstance(value, list | tuple) or len(value) != length:
            raise self._error(key, value)
        return tuple(self._scalar(key, base, v, whole=value) for v in value)

    def _error(self, key: str, value: Any) -> LinterpError:
        return LinterpError(f"config key '{key}' must be {self.describe()}; got {value!r}")

    def _scalar(self, key: str, base: str, v: Any, whole: Any = None) -> Any:
        shown = v if whole is None else whole
        if base == "bool":
            if not isinstance(v, bool):
                raise self._error(key, shown)
            return v
        if base == "str":
            if not isinstance(v, str) or (self.choices and v not in self.choices):
                raise self._error(key, shown)
            return v
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self._error(key, shown)
        if base == "int":
            if isinstance(v, float):
                if not v.is_integer():
                    raise self._error(key, shown)
                v = int(v)
        else:
            v = float(v)
            if not math.isfinite(v):
                raise self._error(key, shown)
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            raise self._error(key, shown)
        if self.high is not None and (v > self.high or (self.high_open and v == self.high)):
            raise self._error(key, shown)
        return v


# ----------------------------------------------------------------------------- the parts

_MJ = ("mujoco",)


def _mujoco(doc: str, high: float | None = None) -> Field:
    return Field("float", None, doc, 0.0, high, True, kinds=_MJ)


_BASE: dict[str, dict[str, Field]] = {
    "scenario": {
        "name": Field("str", "table1", "short scenario name used in titles"),
        "description": Field("str", "", "one line shown in reports"),
    },
    "simulation": {
        "Ts": Field("float", 0.1, "sampling period in s (paper Sec. 4.1)", 0.0, 10.0, True),
        "n_steps": Field(
            "int",
            None,
            "control steps per run; absent = all the reference allows",
            1,
            10_000_000,
        ),
        "divergence_distance": Field(
            "float", 10.0, "position error in m beyond which a run is diverged", 0.0, None, True
        ),
    },
    "trajectory": {
        "kind": Field(
            "str",
            "sinusoid",
            "reference builder",
            choices=("sinusoid", "line", "square", "circle", "lemniscate", "csv"),
        ),
        "duration": Field(
            "float",
            None,
            "length in s",
            0.0,
            None,
            True,
            kinds=("sinusoid", "line", "circle", "lemniscate"),
        ),
        "amplitude": Field(
            "float", None, "sinusoid amplitude in m", 0.0, None, True, kinds=("sinusoid",)
        ),
        "omega": Field(
            "float",
            None,
            "angular frequency in rad/s",
            0.0,
            None,
            True,
            kinds=("sinusoid", "lemniscate"),
        ),
        "speed": Field(
            "float",
            None,
            "speed along the path in m/s (sinusoid: along x)",
            0.0,
            None,
            True,
            kinds=("sinusoid", "line", "square", "circle"),
        ),
        "start": Field(
            ("float", 2),
            None,
            "start point (x, y) in m",
            kinds=("sinusoid", "line", "square", "circle"),
        ),
        "heading": Field("float", None, "line direction in rad", kinds=("line",)),
        "side": Field("float", None, "square side in m", 0.0, None, True, kinds=("square",)),
        "radius": Field("float", None, "circle radius in m", 0.0, None, True, kinds=("circle",)),
        "laps": Field("float", None, "number of laps", 0.0, None, True, kinds=("square", "circle")),
        "a": Field(
            "float", None, "lemniscate half-width in m", 0.0, None, True, kinds=("lemniscate",)
        ),
        "center": Field(("float", 2), None, "lemniscate centre in m", kinds=("lemniscate",)),
        "path": Field("str", None, "CSV file with columns t, x, y", kinds=("csv",)),
        "resample": Field("bool", None, "interpolate a CSV onto the Ts grid", kinds=("csv",)),
    },
    "plant": {
        "kind": Field("str", "pioneer", "plant model", choices=PLANTS),
        "parameters": Field(
            "str",
            None,
            "identified θ1..θ6 set of the dynamic model (docs/reproduction.md)",
            choices=("p3dx-laser", "p3dx", "pioneer2"),
            kinds=("pioneer",),
        ),
        "a": Field(
            "float", None, "offset of the tracked point from the axle in m", kinds=("pioneer",)
        ),
        "substeps": Field(
            "int", None, "RK4 substeps per Ts", 1, 10_000, kinds=("pioneer", "mobilesim")
        ),
        "u_max": Field(
            "float", None, "speed / command limit in m/s", 0.0, None, True, kinds=("pioneer",)
        ),
        "w_max": Field(
            "float",
            None,
            "angular speed / command limit in rad/s",
            0.0,
            None,
            True,
            kinds=("pioneer", "mobilesim", "mujoco"),
        ),
        "du_max": Field(
            "float", None, "acceleration limit in m/s²", 0.0, None, True, kinds=("pioneer",)
        ),
        "dw_max": Field(
            "float",
            None,
            "angular acceleration limit in rad/s²",
            0.0,
            None,
            True,
            kinds=("pioneer",),
        ),
        "saturate": Field("bool", None, "clamp commands and speeds", kinds=("pioneer",)),
        "saturate_accel": Field("bool", None, "clamp accelerations", kinds=("pioneer",)),
    },
    "initial": {
        "pose": Field(("float", 3), (0.0, 0.0, 0.0), "initial (x m, y m, θ rad)"),
        "speeds": Field(
            ("float", 2), (0.0, 0.0), "initial (V m/s, W rad/s) of plants with velocity states"
        ),
    },
    "controller": {
        # checked against the families of the run when it is resolved, so that a family
        # of the user's own needs no schema change
        "name": Field(
            "str",
            "li",
            "controller family to tune: li, vfo, kanayama, ramsete, ltvlqr, stanley, pursuit, rpp, "
            "ltvmpc",
        ),
        "v_law": Field("str", "lsq", "linear-velocity law (docs/reproduction.md)", choices=V_LAWS),
        "theta_ref0": Field("str", "state", "θ_ref,0", choices=("state", "tangent")),
        # anti-windup of the LI controller: our extension, not the paper's (controllers.py)
        "antiwindup": Field(
            "str",
            "none",
            "LI anti-windup (not in the paper): none, conditional integration, correction clamp",
            choices=("none", "conditional", "clamp"),
        ),
        "limits": Field(
            ("float", 2),
            None,
            "(V_max m/s, W_max rad/s) for antiwindup='conditional' / saturate_output; "
            "absent = plant.u_max, plant.w_max or the Pioneer's 0.75, 1.745",
        ),
        "clamp": Field(
            "float", None, "bound of antiwindup='clamp' on each ΣK_j·U_j (m, rad)", 0.0, None, True
        ),
        "saturate_output": Field("bool", None, "clip the LI command (V, W) to the limits"),
        "gate": Field(
            "float",
            None,
            "antiwindup='conditional' also freezes while the position error > gate m",
            0.0,
            None,
            True,
        ),
    },
    "cost": {
        "start_time": Field("float", 0.0, "cost window opens at this time in s", 0.0, None),
        "reach_distance": Field(
            "float",
            None,
            "and not before the position error first falls to this many m; absent = no condition",
            0.0,
            None,
            True,
        ),
    },
    "tuning": {
        "n": Field("int", 1000, "simulations per p (paper Sec. 4.1)", 1, 10**12),
        "seed": Field("int", 0, "root of the SeedSequence", 0, None),
        "root_low": Field(
            "float", 0.88, "a of r_i ~ U(a, b) (paper Sec. 4.1)", 0.0, 1.0, True, True
        ),
        "root_high": Field("float", 0.99, "b of r_i ~ U(a, b)", 0.0, 1.0, True, True),
        "chunk_size": Field(
            "int",
            None,
            "simulations per worker task; absent = n split evenly over the jobs",
            1,
            None,
        ),
    },
}

# the mujoco plant's own keys (validated without the optional mujoco package); the ranges
# repeat the constructor's checks so a bad value is reported with its dotted key up front
_BASE["plant"].update(
    {
        "friction": _mujoco("tyre–floor sliding friction coefficient (mujoco)"),
        "mass": _mujoco("chassis mass in kg (mujoco)"),
        "kv": _mujoco("wheel servo proportional gain in N m s/rad (mujoco)"),
        "ki": _mujoco("wheel servo integral gain in N m/rad (mujoco)"),
        "torque_limit": _mujoco("per-wheel torque limit in N m (mujoco)"),
        "armature": Field(
            "float", None, "reflected motor inertia per wheel in kg m² (mujoco)", 0.0, kinds=_MJ
        ),
        "timestep": _mujoco("MuJoCo integration step in s; Ts must be a multiple (mujoco)", 0.01),
        "effective_track": _mujoco("track b of the skid-steer mapping in m (mujoco)"),
        "v_max": _mujoco("forward speed command limit in m/s (mujoco)"),
        "accel": _mujoco("firmware acceleration ramp in m/s² (mujoco)"),
        "rot_accel": _mujoco("firmware angular acceleration ramp in rad/s² (mujoco)"),
        "stepping": Field(
            "str",
            None,
            "MuJoCo stepping: one rollout call per run and sample (Ts/h steps), or the per-step loop; the same bits (mujoco)",
            choices=("rollout", "loop"),
            kinds=_MJ,
        ),  # fmt: skip
        "cone": Field(
            "str",
            None,
            "MuJoCo friction cone; pyramidal needs stepping = rollout (mujoco)",
            choices=("elliptic", "pyramidal"),
            kinds=_MJ,
        ),  # fmt: skip
        "nthread": Field("int", None, "threads of the rollout stepping (mujoco)", 1, kinds=_MJ),
    }
)

_POS = {"low": 0.0, "low_open": True}
_EXPERIMENT_COMMON = {
    "pose": Field(("float", 3), None, "robot's initial (x m, y m, θ rad)"),
    "speeds": Field(("float", 2), None, "robot's initial (V m/s, W rad/s)"),
    "start_time": Field("float", None, "cost window opens at this time in s", 0.0, None),
    "reach_distance": Field(
        "float", None, "and not before the error first falls to this many m", 0.0, None, True
    ),
}
_EXPERIMENTS: dict[str, dict[str, Field]] = {
    "experiments": {
        "results": Field("str", None, "directory searched for tune_*.parquet"),
        "use_tuning": Field("bool", None, "take gains from tuning files when present"),
    },
    "experiments.square": {
        "side": Field("float", None, "square side in m", **_POS),
        "speed": Field("float", None, "reference speed in m/s [paper: 0.3]", **_POS),
        "start": Field(("float", 2), None, "first reference point in m [paper: (1, 1)]"),
        "laps": Field("float", None, "laps of the square", **_POS),
        **_EXPERIMENT_COMMON,
    },
    "experiments.disturbance": {
        "amplitude": Field("float", None, "sinusoid amplitude in m", **_POS),
        "omega": Field("float", None, "sinusoid angular frequency in rad/s", **_POS),
        "speed": Field("float", None, "reference speed along x in m/s", **_POS),
        "duration": Field("float", None, "length in s", **_POS),
        "bound": Field(
            "float", None, "δ_V, δ_W ~ U(−bound, bound) [paper: 0.2]", 0.0, 1.0, False, True
        ),
        "runs": Field("int", None, "number of seeds M", 1, 100_000),
        "seed": Field("int", None, "root of the disturbance SeedSequence", 0, None),
        **_EXPERIMENT_COMMON,
    },
    "experiments.circles": {
        "radii": Field(("float", 3), None, "circle radii in m [paper: 1.5, 2.5, 3.5]"),
        "speed": Field("float", None, "reference speed in m/s", **_POS),
        "start": Field(("float", 2), None, "common point of the circles in m [paper: (1.5, 0)]"),
        "laps": Field("float", None, "laps of each circle", **_POS),
        **_EXPERIMENT_COMMON,
    },
    "gains.C1": {"roots": Field(("float", 1), None, "root of C1 (p = 0): k = r1")},
    "gains.C2": {"roots": Field(("float", 2), None, "roots of C2 (p = 1), eq. (26)")},
    "gains.C3": {"roots": Field(("float", 3), None, "roots of C3 (p = 2), eq. (27)")},
    "gains.C4": {
        "k_p": Field("float", None, "VFO k_p in 1/s", **_POS),
        "k_a": Field("float", None, "VFO k_a in 1/s (> k_p)", **_POS),
    },
    "gains.C5": {
        "K_x": Field("float", None, "Kanayama K_x in 1/s", **_POS),
        "K_y": Field("float", None, "Kanayama K_y in 1/m²", **_POS),
        "K_theta": Field("float", None, "Kanayama K_theta in 1/m", **_POS),
    },
}


def _family_fields(fam: ControllerFamily) -> dict[str, Field]:
    """``tuning.<family>.<quantity>`` = [low, high] for each range a baseline samples."""
    return {
        name: Field(
            ("float", 2),
            None,
            f"[low, high] of the uniform draw of {name} {fam.units.get(name, '')} "
            f"(absent = {list(lo_hi)})".replace("  ", " "),
        )
        for name, lo_hi in fam.ranges.items()
    }


# ----------------------------------------------------------------------------- the schema


@dataclass(frozen=True)
class Schema:
    """Every declared key, {dotted key: Field}; :meth:`validate` checks a flat table."""

    fields: Mapping[str, Field]

    def sections(self) -> list[str]:
        return sorted({k.split(".", 1)[0] for k in self.fields})

    def allowed_keys(self, section: str) -> str:
        names = sorted(k.split(".", 1)[1] for k in self.fields if k.split(".", 1)[0] == section)
        return ", ".join(names)

    def _unknown(self, key: str) -> LinterpError:
        section = key.split(".", 1)[0]
        if section in self.sections() and "." in key:
            return LinterpError(
                f"unknown config key '{key}'; section [{section}] allows: "
                f"{self.allowed_keys(section)}"
            )
        if key in self.sections():
            return LinterpError(
                f"config key '{key}' is the section [{key}]; set one of its keys: "
                f"{self.allowed_keys(key)}"
            )
        return LinterpError(
            f"unknown config key '{key}'; known sections: {', '.join(self.sections())}"
        )

    def validate(self, flat: Mapping[str, Any]) -> dict[str, Any]:
        """Check every key, fill the defaults, check the ``kinds`` and cross-key rules."""
        resolved: dict[str, Any] = {}
        for key, value in flat.items():
            if key not in self.fields:
                raise self._unknown(key)
            resolved[key] = self.fields[key].check(key, value)
        for key, f in self.fields.items():
            if key not in resolved and f.default is not None:
                resolved[key] = f.check(key, f.default)
        for key in resolved:
            kinds = self.fields[key].kinds
            section = key.rsplit(".", 1)[0]
            kind = resolved.get(f"{section}.kind")
            if kinds is not None and kind not in kinds:
                raise LinterpError(
                    f"config key '{key}' does not apply to {section}.kind = {kind!r} "
                    f"(it applies to: {', '.join(kinds)})"
                )
        lo, hi = resolved.get("tuning.root_low"), resolved.get("tuning.root_high")
        if lo is not None and hi is not None and not lo < hi:
            raise LinterpError(
                f"config keys 'tuning.root_low' < 'tuning.root_high' required (0 < a < b < 1); "
                f"got a={lo!r}, b={hi!r}"
            )
        return resolved

    def table(self) -> str:
        """The schema as a Markdown table (the configuration reference in docs/)."""
        rows = ["| key | allowed | default | meaning |", "|---|---|---|---|"]
        for key, f in sorted(self.fields.items()):
            d = "—" if f.default is None else f"`{f.default}`"
            rows.append(f"| `{key}` | {f.describe()} | {d} | {f.doc} |")
        return "\n".join(rows)


def build_schema(families: Iterable[ControllerFamily] = FAMILIES.values()) -> Schema:
    """The schema of the parts that exist: scenario, plants, experiments and, for each
    family with sampling ranges of its own (not LI, whose roots are ``tuning.root_*``),
    its ``tuning.<family>.*`` keys."""
    fields: dict[str, Field] = {}
    parts = dict(_BASE) | _EXPERIMENTS
    for fam in families:
        if fam.name != "li" and fam.ranges:
            parts[f"tuning.{fam.name}"] = _family_fields(fam)
    for prefix, entries in parts.items():
        for name, f in entries.items():
            fields[f"{prefix}.{name}"] = f
    return Schema(fields)


@functools.cache
def default_schema() -> Schema:
    """The schema of the built-in parts (what every command validates against)."""
    return build_schema()
