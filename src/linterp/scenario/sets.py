"""Scenario sets: seeded distributions of closed-loop scenarios, described in TOML.

A scenario set says where gains must work: the kinds of trajectory and their parameter
ranges, the robot's initial state relative to the reference, the plant's uncertainty and
an optional actuator disturbance (Sec. 5.2). Scenarios are drawn S at a time; scenario i
of stream ``stream`` draws from ``SeedSequence(seed, spawn_key=(1000, stream, i))`` only, so a
draw depends on (seed, stream, i) and never on how many scenarios are drawn, in what
chunks, or on which worker. Tuning uses stream 0 and held-out validation stream 1: the
two never share a random number. Every scenario of a set has the same Ts and number of
steps, so candidates × scenarios run as one batch (see :mod:`linterp.tuning.robust`).

Ranges in the TOML are a number (fixed), ``[low, high]`` (uniform) or a list of
``[low, high]`` intervals (uniform over their union, by length). The Sec. 5 experiments
are the held-out test: a set whose support contains one of them is refused
(:func:`check_held_out`; docs/scenario-sets.md states the rule).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.trajectories import Reference, make_reference
from ..errors import LinterpError
from ..plants import PIONEER_PARAMETERS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "TUNING_STREAM",
    "VALIDATION_STREAM",
    "TRAJECTORY_KINDS",
    "TrajectoryKind",
    "Range",
    "ScenarioSet",
    "DrawnScenario",
    "Families",
    "load_scenario_set",
    "packaged_sets",
    "experiment_points",
    "check_held_out",
]

TUNING_STREAM = 0
VALIDATION_STREAM = 1
# first spawn-key entry of every scenario draw: the candidate draws of linterp.tuning use
# keys (p,) and (p, s), s a controller family's stream, with p <= 20, so no scenario
# ever shares their numbers
SCENARIO_KEY = 1000
SETS_DIR = Path(__file__).resolve().parents[1] / "data" / "scenario_sets"

# the drawn parameters of each kind of trajectory, in draw order (one uniform number each)
TRAJECTORY_KINDS: dict[str, tuple[str, ...]] = {
    "sinusoid": ("amplitude", "omega", "speed"),
    "line": ("speed",),
    "circle": ("radius", "speed"),
    "square": ("side", "speed"),
    "lemniscate": ("a", "omega"),
    "csv": (),
}
# names of the Sec. 5 experiments (a set or entry so named is refused)
EXPERIMENT_NAMES = ("square", "disturbance", "circles", "experiments", "sec5")
# containment tolerance of the held-out rule: 2 % of the value plus HELD_OUT_ABS
HELD_OUT_REL = 0.02
HELD_OUT_ABS = 1e-3  # and 1 mm, 1 mrad, 0.001 m/s … so that a zero is widened too
# CSV paths closer than this (m, every common sample, both started at the origin) to an
# experiment reference count as that reference
HELD_OUT_PATH = 0.05


@dataclass(frozen=True)
class Range:
    """A union of closed intervals; a draw is uniform over their total length."""

    intervals: tuple[tuple[float, float], ...]

    @classmethod
    def parse(cls, key: str, value, low=-math.inf, high=math.inf) -> Range:
        vals = value if isinstance(value, list) else [value, value]
        if vals and all(isinstance(v, list) for v in vals):
            ivs = vals
        elif len(vals) == 2 and all(isinstance(v, int | float) for v in vals):
            ivs = [vals]
        else:
            raise LinterpError(
                f"scenario set key '{key}' must be a number, [low, high] or a list of "
                f"[low, high]; got {value!r}"
            )
        out = []
        for iv in ivs:
            ok = len(iv) == 2 and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in iv
            )
            if not ok or not (low <= iv[0] <= iv[1] <= high) or not all(map(math.isfinite, iv)):
                raise LinterpError(
                    f"scenario set key '{key}' must hold intervals low <= high within "
                    f"[{low:g}, {high:g}]; got {value!r}"
                )
            out.append((float(iv[0]), float(iv[1])))
        return cls(tuple(out))

    def sample(self, u: float) -> float:
        """The value at quantile u ∈ [0, 1) of the uniform law on the union."""
        lengths = np.array([b - a for a, b in self.intervals])
        total = lengths.sum()
        if total == 0.0:  # points only: one of them, uniformly
            return self.intervals[min(int(u * len(self.intervals)), len(self.intervals) - 1)][0]
        pos = u * total
        for (a, _b), length in zip(self.intervals, lengths, strict=True):
            if pos <= length:
                return a + pos if length > 0 else a
            pos -= length
        return self.intervals[-1][1]

    def contains(self, v: float, angle: bool = False) -> bool:
        """v inside an interval widened by the held-out tolerance (angles mod 2π)."""
        tol = HELD_OUT_REL * abs(v) + HELD_OUT_ABS
        for a, b in self.intervals:
            if angle:
                if b - a + 2 * tol >= 2 * math.pi:
                    return True
                w = (v - (a - tol)) % (2 * math.pi)
                if w <= b - a + 2 * tol:
                    return True
            elif a - tol <= v <= b + tol:
                return True
        return False


@dataclass(frozen=True)
class TrajectoryKind:
    """One ``[[trajectory]]`` entry: a kind of reference, its weight and parameter ranges."""

    kind: str
    weight: float
    params: dict  # name -> Range
    paths: tuple = ()  # csv files
    label: str = ""
    family: str = ""  # the entry's family when the set groups by label


@dataclass(frozen=True)
class DrawnScenario:
    """One drawn scenario: a shared-Ts reference, the initial state, plant, disturbance."""

    index: int
    kind: str
    params: dict
    reference: Reference
    pose0: np.ndarray  # (3,)
    speeds0: np.ndarray  # (2,)
    parameters: str  # the identified set drawn
    theta: np.ndarray  # (6,) θ1..θ6 after the spread
    disturbance_bound: float  # 0: no disturbance
    deltas: np.ndarray  # (n_steps, 2) actuator disturbance δ_V, δ_W (zeros when off)
    offset: float
    at_rest: bool
    family: str = ""  # the stratum this scenario belongs to (:meth:`ScenarioSet.family_of`)
    gain: np.ndarray | None = None  # (2,) actuator gain error (δ_V, δ_W) held for the run
    E: np.ndarray | None = None  # (n_steps, 3) additive E_n of eq. (18), or None
    noise: np.ndarray | None = None  # (n_steps + 1, 3) pose measurement noise, or None
    delay: int = 0  # control delay, samples

    @property
    def actuated(self) -> bool:
        """Whether the commands are scaled: a Sec. 5.2 disturbance or a held gain error."""
        return self.disturbance_bound > 0 or (self.gain is not None and bool(np.any(self.gain)))


@dataclass(frozen=True)
class Families:
    """How a set's scenarios group into families (strata) and how the groups combine.

    ``by`` is ``kind-start`` (trajectory kind × at rest or moving, e.g. ``circle/rest``)
    or ``label`` (each ``[[trajectory]]`` entry's ``family``, default its kind).
    ``aggregate`` is ``max`` (the worst family) or ``mean`` (weighted by ``weights``,
    default 1 each). ``unpassable`` names families no causal controller can pass: they
    are reported but never enter a stratified objective or its feasibility test, except
    that a divergence there still makes a candidate infeasible. ``stratify``: the
    set's robust objective is the stratified one.
    """

    by: str = "kind-start"
    aggregate: str = "max"
    weights: tuple = ()  # ((family, weight), ...)
    unpassable: tuple = ()
    stratify: bool = False

    def weight(self, name: str) -> float:
        return dict(self.weights).get(name, 1.0)


@dataclass(frozen=True)
class ScenarioSet:
    """A validated scenario set (see the module docstring and docs/scenario-sets.md)."""

    name: str
    description: str
    Ts: float
    n_steps: int
    divergence_distance: float
    trajectories: tuple[TrajectoryKind, ...]
    offset: Range
    bearing: Range
    heading_error: Range
    at_rest: float
    parameters: tuple[str, ...]
    spread: float
    saturate: bool
    disturbance_probability: float
    disturbance_bound: Range
    source: str = ""
    speeds: tuple | None = None  # (V, W) of a moving start; None: the reference's at t = 0
    families: Families = Families()
    mismatch: dict | None = None  # name -> Range of the [mismatch] section, or None
    window: str = "reach"  # the named cost window the set asks its question in
    members: tuple = ()  # ((ScenarioSet, weight), ...) of a composed set, else empty

    def family_of(self, traj: TrajectoryKind, at_rest: bool) -> str:
        """The family of a scenario drawn from entry ``traj`` (see :class:`Families`)."""
        if self.families.by == "label":
            return traj.family or traj.kind
        return f"{traj.kind}/{'rest' if at_rest else 'moving'}"

    @property
    def duration(self) -> float:
        return self.n_steps * self.Ts

    def draw(self, seed: int, count: int, start: int = 0, stream: int = TUNING_STREAM):
        """Scenarios start .. start + count − 1 of ``stream``; each from (seed, stream, i)."""
        _check_int("seed", seed, 0)
        _check_int("count", count, 1)
        _check_int("start", start, 0)
        return [self.draw_one(seed, i, stream) for i in range(start, start + count)]

    def draw_one(self, seed: int, i: int, stream: int = TUNING_STREAM) -> DrawnScenario:
        """Scenario i: a fixed layout of uniform numbers from SeedSequence(seed, (1000, stream, i))."""
        if self.members:
            return self._draw_member(seed, i, stream)
        rng = np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(SCENARIO_KEY, stream, i))
        )
        w = np.array([t.weight for t in self.trajectories])
        traj = self.trajectories[_pick(rng.random(), w / w.sum())]
        params = {k: traj.params[k].sample(rng.random()) for k in TRAJECTORY_KINDS[traj.kind]}
        u_path = rng.random()
        ref = self._reference(traj, params, u_path)
        u = rng.random(4)  # offset, bearing, heading error, at rest
        d = self.offset.sample(u[0])
        beta, he = self.bearing.sample(u[1]), self.heading_error.sample(u[2])
        rest = bool(u[3] < self.at_rest)
        tau = math.atan2(ref.dy[0], ref.dx[0])
        pose = np.array(
            [ref.x[0] + d * math.cos(tau + beta), ref.y[0] + d * math.sin(tau + beta), tau + he]
        )
        moving = self.speeds if self.speeds is not None else (ref.speed[0], ref.angular_rate[0])
        speeds = np.zeros(2) if rest else np.array(moving, dtype=float)
        name = self.parameters[
            _pick(rng.random(), np.full(len(self.parameters), 1 / len(self.parameters)))
        ]
        spread = self.spread * (2.0 * rng.random(6) - 1.0)
        theta = np.asarray(PIONEER_PARAMETERS[name]) * (1.0 + spread)
        on = rng.random() < self.disturbance_probability
        bound = self.disturbance_bound.sample(rng.random()) if on else 0.0
        deltas = np.zeros((self.n_steps, 2))
        if on and bound > 0:
            drng = np.random.default_rng(
                np.random.SeedSequence(seed, spawn_key=(SCENARIO_KEY, stream, i, 1))
            )
            deltas = drng.uniform(-bound, bound, size=(self.n_steps, 2))
        if traj.kind == "csv":
            params = {
                "path": str(traj.paths[min(int(u_path * len(traj.paths)), len(traj.paths) - 1)])
            }
        sc = DrawnScenario(
            i, traj.kind, params, ref, pose, speeds, name, theta, bound, deltas, d, rest,
            self.family_of(traj, rest),
        )  # fmt: skip
        if self.mismatch is None:
            return sc
        from .mismatch import draw_mismatch

        return draw_mismatch(self, sc, seed, stream)

    def _draw_member(self, seed: int, i: int, stream: int) -> DrawnScenario:
        """Scenario i of a composed set: a member drawn by weight from
        SeedSequence(seed, (1000, stream, i, 4)), then that member's own scenario i; its
        family is ``member:family``."""
        import dataclasses

        rng = np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(SCENARIO_KEY, stream, i, 4))
        )
        w = np.array([m[1] for m in self.members])
        member = self.members[_pick(rng.random(), w / w.sum())][0]
        sc = member.draw_one(seed, i, stream)
        return dataclasses.replace(sc, family=f"{member.name}:{sc.family}")

    def _reference(self, traj: TrajectoryKind, params: dict, u_path: float) -> Reference:
        """The entry's reference over exactly n_steps + 1 samples at Ts."""
        Ts, dur = self.Ts, self.duration
        if traj.kind == "csv":
            path = traj.paths[min(int(u_path * len(traj.paths)), len(traj.paths) - 1)]
            ref = make_reference("csv", Ts, path=path)
        elif traj.kind == "square":
            laps = (dur + 2 * Ts) * params["speed"] / (4 * params["side"])
            ref = make_reference("square", Ts, start=(0.0, 0.0), laps=laps, **params)
        else:
            ref = make_reference(traj.kind, Ts, duration=dur + Ts, **params)
        return _cut(ref, self.n_steps)


def _pick(u: float, probs: np.ndarray) -> int:
    return int(min(np.searchsorted(np.cumsum(probs), u, side="right"), probs.size - 1))


def _cut(ref: Reference, n_steps: int) -> Reference:
    if ref.n_steps < n_steps:
        raise LinterpError(
            f"reference {ref.name!r} has {ref.n_steps} steps; the scenario set needs {n_steps}"
        )
    f = {k: getattr(ref, k)[: n_steps + 1].copy() for k in ("x", "y", "dx", "dy", "ddx", "ddy")}
    return Reference(ref.Ts, name=ref.name, **f)


def _check_int(name: str, v, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < low:
        raise LinterpError(f"{name} must be an integer >= {low}; got {v!r}", param=name)
    return int(v)


_TOP = {"set", "trajectory", "initial", "plant", "disturbance", "families", "mismatch"}
_KEYS = {
    "set": {
        "name", "description", "Ts", "duration", "divergence_distance", "window", "compose",
        "weights",
    },
    "initial": {"offset", "bearing", "heading_error", "at_rest", "speeds"},
    "plant": {"parameters", "spread", "saturate"},
    "disturbance": {"probability", "bound"},
    "families": {"by", "aggregate", "weights", "unpassable", "stratify"},
    "mismatch": {
        "probability", "gain_V", "gain_W", "theta_bias", "wheel_radius", "track",
        "E_constant", "E_ramp", "noise_x", "noise_y", "noise_theta", "delay",
    },
}  # fmt: skip
# physical bounds of the drawn trajectory parameters (all > 0)
_PARAM_LOW = 1e-9


def packaged_sets() -> list[str]:
    """Names of the scenario sets shipped with linterp."""
    return sorted(p.stem for p in SETS_DIR.glob("*.toml"))


def _listed_sets() -> list[str]:
    """The packaged sets as messages list them: nominal, offset, robust, then the rest."""
    first = ("nominal", "offset", "robust")
    return sorted(
        packaged_sets(), key=lambda n: (n not in first, first.index(n) if n in first else 0, n)
    )


def load_scenario_set(scenario_set: str | Path) -> ScenarioSet:
    """A packaged set by name (nominal, offset, robust, …: :func:`packaged_sets`) or a TOML
    file, validated."""
    path = Path(scenario_set)
    if not path.suffix and (SETS_DIR / f"{scenario_set}.toml").is_file():
        path = SETS_DIR / f"{scenario_set}.toml"
    if not path.is_file():
        raise LinterpError(
            f"scenario_set must be one of {', '.join(_listed_sets())} or a TOML file; "
            f"got {str(scenario_set)!r}",
            param="scenario_set",
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise LinterpError(f"scenario set '{path}' is not valid TOML: {exc}") from None
    except (UnicodeDecodeError, OSError) as exc:  # a binary file, a directory …
        raise LinterpError(f"scenario set '{path}' cannot be read as UTF-8 text: {exc}") from None
    sset = parse_scenario_set(data, base=path.parent, source=str(path))
    check_held_out(sset)
    return sset


def _section(data: dict, name: str) -> dict:
    sec = data.get(name, {})
    if not isinstance(sec, dict):
        raise LinterpError(f"scenario set section [{name}] must be a table")
    unknown = sorted(set(sec) - _KEYS[name])
    if unknown:
        raise LinterpError(
            f"scenario set key '{name}.{unknown[0]}' is unknown; allowed: {', '.join(sorted(_KEYS[name]))}"
        )
    return sec


def _number(key: str, v, low: float, high: float, low_open: bool = False) -> float:
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or not (low < v if low_open else low <= v) or v > high:
        lo = "(" if low_open else "["
        raise LinterpError(
            f"scenario set key '{key}' must be a number in {lo}{low:g}, {high:g}]; got {v!r}"
        )
    return float(v)


# the longest set name: it goes into file names (tune_{set}_{controller}_p{p}_…_candidates
# .parquet) that must stay within the 255 bytes a file system allows
SET_NAME_MAX = 100


def _set_name(name) -> str:
    """``set.name``: a non-empty plain file-name part, printable, at most 100 bytes."""
    if not isinstance(name, str) or not name:
        raise LinterpError("scenario set key 'set.name' must be a non-empty string")
    bad = not name.isprintable() or "/" in name or "\\" in name or name in (".", "..")
    if bad or len(name.encode()) > SET_NAME_MAX:
        raise LinterpError(
            f"scenario set key 'set.name' must be printable, without '/', and at most "
            f"{SET_NAME_MAX} bytes (it names the output files); got {name[:40]!r}"
            + ("…" if len(name) > 40 else "")
        )
    return name


def parse_scenario_set(data: dict, base: Path = Path("."), source: str = "") -> ScenarioSet:
    """Validate a scenario-set table (the parsed TOML); errors name the key and range.
    Every CSV the set names is read once here, when the set is loaded: a missing, binary
    or unbounded file is refused before any output exists, not mid-run."""
    sset = _parse_set(data, base, source)
    for traj in sset.trajectories:
        for path in traj.paths:
            make_reference("csv", sset.Ts, path=path)
    return sset


def _parse_set(data: dict, base: Path, source: str) -> ScenarioSet:
    """:func:`parse_scenario_set` without its reading of the CSVs."""
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise LinterpError(
            f"scenario set section '{unknown[0]}' is unknown; allowed: {', '.join(sorted(_TOP))}"
        )
    s, ini, pl, di = (_section(data, k) for k in ("set", "initial", "plant", "disturbance"))
    name = _set_name(s.get("name"))
    if "compose" in s:
        return _composed(data, s, base, source)
    Ts = _number("set.Ts", s.get("Ts", 0.1), 0.0, 10.0, low_open=True)
    duration = _number("set.duration", s.get("duration", 60.0), Ts, 1e5)
    entries = data.get("trajectory")
    if not isinstance(entries, list) or not entries:
        raise LinterpError("scenario set needs at least one [[trajectory]] entry")
    params = pl.get("parameters", ["p3dx-laser"])
    if (
        not isinstance(params, list)
        or not params
        or any(not isinstance(p, str) or p not in PIONEER_PARAMETERS for p in params)
    ):
        raise LinterpError(
            f"scenario set key 'plant.parameters' must be a list of {sorted(PIONEER_PARAMETERS)}; got {params!r}"
        )
    sat = pl.get("saturate", True)
    if not isinstance(sat, bool):
        raise LinterpError(f"scenario set key 'plant.saturate' must be true/false; got {sat!r}")
    return ScenarioSet(
        name=name,
        description=str(s.get("description", "")),
        Ts=Ts,
        n_steps=int(round(duration / Ts)),
        divergence_distance=_number(
            "set.divergence_distance", s.get("divergence_distance", 10.0), 0.0, 1e6, True
        ),
        trajectories=tuple(_trajectory_kind(t, j, base) for j, t in enumerate(entries)),
        offset=Range.parse("initial.offset", ini.get("offset", 0.0), 0.0, 1e3),
        bearing=Range.parse(
            "initial.bearing", ini.get("bearing", [-math.pi, math.pi]), -2 * math.pi, 2 * math.pi
        ),
        heading_error=Range.parse(
            "initial.heading_error", ini.get("heading_error", 0.0), -math.pi, math.pi
        ),
        at_rest=_number("initial.at_rest", ini.get("at_rest", 1.0), 0.0, 1.0),
        parameters=tuple(params),
        spread=_number("plant.spread", pl.get("spread", 0.0), 0.0, 0.5),
        saturate=sat,
        disturbance_probability=_number(
            "disturbance.probability", di.get("probability", 0.0), 0.0, 1.0
        ),
        disturbance_bound=Range.parse("disturbance.bound", di.get("bound", 0.2), 0.0, 0.99),
        source=source,
        speeds=_speeds(ini.get("speeds")),
        families=_families(_section(data, "families")),
        mismatch=_mismatch(data),
        window=_window(s.get("window", "reach")),
    )


def _composed(data: dict, s: dict, base: Path, source: str) -> ScenarioSet:
    """A set composed of other sets (``set.compose``: names or files, ``set.weights``):
    each member keeps its trajectories, start, plant, disturbance and mismatch; they must
    share Ts and the duration. The composed set's families are ``member:family``; a
    member's unpassable families stay unpassable."""
    import dataclasses

    names = s["compose"]
    if not isinstance(names, list) or not names or not all(isinstance(x, str) for x in names):
        raise LinterpError("scenario set key 'set.compose' must be a non-empty list of set names")
    extra = sorted(set(data) - {"set", "families"})
    if extra:
        raise LinterpError(
            f"a composed scenario set has only [set] and [families]; got [{extra[0]}]"
        )
    weights = s.get("weights", [1.0] * len(names))
    if not isinstance(weights, list) or len(weights) != len(names):
        raise LinterpError("scenario set key 'set.weights' must give one weight per composed set")
    ws = [_number(f"set.weights[{j}]", w, 0.0, 1e6, low_open=True) for j, w in enumerate(weights)]
    members = [load_scenario_set(n if not n.endswith(".toml") else base / n) for n in names]
    first = members[0]
    for m in members[1:]:
        if (
            abs(m.Ts - first.Ts) > 1e-12
            or m.n_steps != first.n_steps
            or m.saturate != first.saturate
        ):
            raise LinterpError(
                f"composed set '{m.name}' has Ts={m.Ts}, {m.n_steps} steps; '{first.name}' has "
                f"Ts={first.Ts}, {first.n_steps}: they must be equal (and both saturate or not)"
            )
    fam = _families(_section(data, "families"))
    unpass = tuple(f"{m.name}:{u}" for m in members for u in m.families.unpassable)
    fam = dataclasses.replace(fam, by="label", unpassable=tuple(fam.unpassable) + unpass)
    return dataclasses.replace(
        first, name=s["name"], description=str(s.get("description", "")), source=source,
        families=fam, window=_window(s.get("window", "reach")), mismatch=None,
        members=tuple(zip(members, ws, strict=True)),
    )  # fmt: skip


def _window(text) -> str:
    """The set's named window (linterp.scenario.windows), checked, as its label."""
    from .windows import parse_window

    if not isinstance(text, str):
        raise LinterpError(f"scenario set key 'set.window' must be a string; got {text!r}")
    try:
        return parse_window(text).label
    except LinterpError as exc:
        raise LinterpError(f"scenario set key 'set.window': {exc}") from None


def _mismatch(data: dict) -> dict | None:
    """The ``[mismatch]`` section as name -> Range (scenario.mismatch), or None."""
    if "mismatch" not in data:
        return None
    from .mismatch import parse_mismatch

    return parse_mismatch(_section(data, "mismatch"))


def _families(sec: dict) -> Families:
    """The ``[families]`` section (every key optional)."""
    by = sec.get("by", "kind-start")
    if by not in ("kind-start", "label"):
        raise LinterpError(
            f"scenario set key 'families.by' must be kind-start or label; got {by!r}"
        )
    agg = sec.get("aggregate", "max")
    if agg not in ("max", "mean"):
        raise LinterpError(
            f"scenario set key 'families.aggregate' must be max or mean; got {agg!r}"
        )
    w = sec.get("weights", {})
    if not isinstance(w, dict):
        raise LinterpError("scenario set key 'families.weights' must be a table {family = weight}")
    weights = tuple((str(k), _number(f"families.weights.{k}", v, 0.0, 1e6)) for k, v in w.items())
    un = sec.get("unpassable", [])
    if not isinstance(un, list) or not all(isinstance(x, str) for x in un):
        raise LinterpError("scenario set key 'families.unpassable' must be a list of family names")
    st = sec.get("stratify", False)
    if not isinstance(st, bool):
        raise LinterpError(f"scenario set key 'families.stratify' must be true/false; got {st!r}")
    return Families(by, agg, weights, tuple(un), st)


def _speeds(v) -> tuple | None:
    if v is None:
        return None
    ok = isinstance(v, list) and len(v) == 2
    numbers = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    if not numbers or not all(math.isfinite(x) for x in v):
        raise LinterpError(f"scenario set key 'initial.speeds' must be [V m/s, W rad/s]; got {v!r}")
    return (float(v[0]), float(v[1]))


def _trajectory_kind(f: dict, j: int, base: Path) -> TrajectoryKind:
    where = f"trajectory[{j}]"
    kind = f.get("kind") if isinstance(f, dict) else None
    if kind not in TRAJECTORY_KINDS:
        raise LinterpError(
            f"scenario set key '{where}.kind' must be one of {', '.join(TRAJECTORY_KINDS)}; got {kind!r}"
        )
    allowed = {"kind", "weight", "label", "family", *TRAJECTORY_KINDS[kind]} | (
        {"paths"} if kind == "csv" else set()
    )
    unknown = sorted(set(f) - allowed)
    if unknown:
        raise LinterpError(
            f"scenario set key '{where}.{unknown[0]}' is unknown for kind {kind!r}; allowed: {', '.join(sorted(allowed))}"
        )
    missing = [k for k in TRAJECTORY_KINDS[kind] if k not in f]
    if missing:
        raise LinterpError(f"scenario set key '{where}.{missing[0]}' is required for kind {kind!r}")
    weight = _number(f"{where}.weight", f.get("weight", 1.0), 0.0, 1e6, low_open=True)
    ranges = {k: Range.parse(f"{where}.{k}", f[k], _PARAM_LOW, 1e3) for k in TRAJECTORY_KINDS[kind]}
    paths: tuple = ()
    if kind == "csv":
        raw = f.get("paths")
        if not isinstance(raw, list) or not raw or not all(isinstance(p, str) for p in raw):
            raise LinterpError(
                f"scenario set key '{where}.paths' must be a non-empty list of CSV file names"
            )
        paths = tuple((base / p) if not Path(p).is_absolute() else Path(p) for p in raw)
    fam = f.get("family", "")
    if not isinstance(fam, str):
        raise LinterpError(f"scenario set key '{where}.family' must be a string; got {fam!r}")
    return TrajectoryKind(kind, weight, ranges, paths, str(f.get("label", "")), fam)


# ----------------------------------------------------------------------------- held out


@dataclass(frozen=True)
class ExperimentPoint:
    """A Sec. 5 experiment in the coordinates of a scenario set."""

    name: str
    kind: str
    params: dict
    offset: float
    bearing: float  # rad, relative to the reference tangent at t = 0
    heading_error: float
    at_rest: bool
    disturbance_bound: float
    reference: Reference


def experiment_points(Ts: float = 0.1) -> list[ExperimentPoint]:
    """The packaged Sec. 5 experiments (data/configs/experiments.toml) as set points."""
    cfg = tomllib.loads(
        (Path(__file__).resolve().parents[1] / "data" / "configs" / "experiments.toml").read_text()
    )
    ex = cfg["experiments"]
    out = []
    sq = ex["square"]
    ref = make_reference("square", Ts, side=sq["side"], speed=sq["speed"], start=tuple(sq["start"]))
    out.append(_point("square", "square", {"side": sq["side"], "speed": sq["speed"]}, ref, sq, 0.0))
    ci = ex["circles"]
    for r in ci["radii"]:
        ref = make_reference("circle", Ts, radius=r, speed=ci["speed"], start=tuple(ci["start"]))
        out.append(
            _point(f"circles r={r:g}", "circle", {"radius": r, "speed": ci["speed"]}, ref, ci, 0.0)
        )
    di = ex["disturbance"]
    par = {k: di[k] for k in ("amplitude", "omega", "speed")}
    ref = make_reference("sinusoid", Ts, duration=di["duration"], **par)
    out.append(_point("disturbance", "sinusoid", par, ref, di, di["bound"]))
    return out


def _point(name, kind, params, ref, sec, bound) -> ExperimentPoint:
    x, y, th = sec["pose"]
    tau = math.atan2(ref.dy[0], ref.dx[0])
    dx, dy = x - ref.x[0], y - ref.y[0]
    d = math.hypot(dx, dy)
    beta = math.atan2(dy, dx) - tau if d > 0 else 0.0
    rest = all(v == 0 for v in sec["speeds"])
    return ExperimentPoint(name, kind, params, d, beta, th - tau, rest, float(bound), ref)


def _same_path(a: Reference, b: Reference) -> bool:
    m = min(a.x.shape[0], b.x.shape[0])
    dx = (a.x[:m] - a.x[0]) - (b.x[:m] - b.x[0])
    dy = (a.y[:m] - a.y[0]) - (b.y[:m] - b.y[0])
    return bool(np.hypot(dx, dy).max() < HELD_OUT_PATH)


def _kind_contains(sset: ScenarioSet, f: TrajectoryKind, e: ExperimentPoint) -> bool:
    if f.kind == "csv":
        return any(_same_path(make_reference("csv", sset.Ts, path=p), e.reference) for p in f.paths)
    return f.kind == e.kind and all(f.params[k].contains(v) for k, v in e.params.items())


def _initial_contains(sset: ScenarioSet, e: ExperimentPoint) -> bool:
    ok = sset.offset.contains(e.offset) and sset.heading_error.contains(e.heading_error, angle=True)
    if e.offset > HELD_OUT_ABS:  # the bearing of a zero offset is meaningless
        ok &= sset.bearing.contains(e.bearing, angle=True)
    ok &= sset.at_rest > 0 if e.at_rest else sset.at_rest < 1
    if e.disturbance_bound > 0:
        ok &= sset.disturbance_probability > 0 and sset.disturbance_bound.contains(
            e.disturbance_bound
        )
    else:
        ok &= sset.disturbance_probability < 1
    return bool(ok)


def check_held_out(sset: ScenarioSet) -> None:
    """Refuse a set that names a Sec. 5 experiment or whose support contains one.

    Name rule: the set's name, an entry's label or a CSV file's stem equals (ignoring
    case) one of EXPERIMENT_NAMES. Support rule: for some experiment point and some
    trajectory entry, every drawn coordinate of the experiment — the trajectory parameters
    (or, for CSV files, the path within HELD_OUT_PATH m), the offset, bearing and
    heading error, at rest or moving, the disturbance — lies in the set's range widened
    by HELD_OUT_REL. The plant and the duration are not coordinates of the rule: it
    errs on the side of refusing.
    """
    labels = [sset.name] + [t.label for t in sset.trajectories]
    labels += [Path(p).stem for t in sset.trajectories for p in t.paths]
    for lab in labels:
        if lab.strip().lower() in EXPERIMENT_NAMES:
            raise LinterpError(
                f"scenario set '{sset.name}': the name {lab!r} is a Sec. 5 experiment, which is "
                "held out of every scenario set"
            )
    for e in experiment_points(sset.Ts):
        if not _initial_contains(sset, e):
            continue
        for j, f in enumerate(sset.trajectories):
            if _kind_contains(sset, f, e):
                raise LinterpError(
                    f"scenario set '{sset.name}': trajectory[{j}] ({f.kind}) with its initial "
                    f"state contains the Sec. 5 experiment '{e.name}', which is held out of "
                    "every scenario set; leave a gap in one of its ranges"
                )
