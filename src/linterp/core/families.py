"""Controller families that Monte Carlo tuning can sample: LI (C1–C3), VFO (C4), Kanayama (C5).

A :class:`ControllerFamily` says which random draws a family needs, how to draw them
and how to build a batched controller from them. The tuning is *given* the family object
(it is pickled to every worker with the rest of the run), so a family defined by a user
works with any number of jobs and any backend, with no registration step. The built-in
families are listed, once, in :data:`FAMILIES`.

The LI family draws the roots r_1..r_{p+1} ~ U(a, b) (paper Sec. 4.1) and maps them to
the gains of eqs. (26)–(27), generalised to any p. The baselines draw their gains
uniformly from ranges, the analogue of the roots ~ U(a, b); VFO needs k_a > k_p, so it
draws k_p and the ratio k_a/k_p > 1. The baselines have no integrators: p only names
their results file.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import LinterpError
from .baselines import VFO, Kanayama
from .controllers import LinearInterpolation
from .gains import gains_from_pair, roots_from_uniform
from .ltvlqr import LQR_DEFAULTS, LTVLQR
from .mpc import LTVMPC
from .paths import RPP_DEFAULTS, PurePursuit, Stanley
from .trackers import Ramsete

__all__ = [
    "ControllerFamily",
    "FAMILIES",
    "LI",
    "LI_PAIR",
    "VFO_FAMILY",
    "KANAYAMA",
    "LTVLQR_FAMILY",
    "RAMSETE_FAMILY",
    "STANLEY_FAMILY",
    "PURSUIT_FAMILY",
    "RPP_FAMILY",
    "LTVMPC_FAMILY",
    "family",
]

Range = tuple[float, float]


@dataclass(frozen=True)
class ControllerFamily:
    """A controller family that tuning can sample.

    draw_columns(p) : names of the drawn columns, e.g. ["r1", "r2"] for p = 1.
    sample(rng, n, p, ranges) : (n, len(draw_columns(p))) array of draws.
    build(draws, p, Ts, options) : a batched controller; ``options`` holds ``v_law`` and
        ``theta_ref0`` (used by LI only). ``.params()`` gives the gain columns.
    ranges : default sampling range of each drawn quantity, {name: (low, high)}.
    floors : exclusive lower bound of each range's low end (VFO's ratio must exceed 1).
    stream : extra spawn-key entry so two families never share random numbers
        (0 for "li" keeps its key (p,)).
    uses_p : False for families without integrators: p must then be 0 (it only names
        the file).
    uses_v_law : False for families without a linear-velocity law (the baselines): their
        runs record ``v_law = "none"`` and an explicit V law is refused.
    """

    name: str
    description: str
    draw_columns: Callable[[int], list[str]]
    sample: Callable[[np.random.Generator, int, int, Mapping[str, Range]], np.ndarray]
    build: Callable[[np.ndarray, int, float, Mapping[str, object]], object]
    ranges: Mapping[str, Range] = field(default_factory=dict)
    floors: Mapping[str, float] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    stream: int = 0
    uses_p: bool = True
    uses_v_law: bool = True

    def check_ranges(self, ranges: Mapping[str, Range]) -> dict[str, Range]:
        """The family's ranges with ``ranges`` applied, each checked ``floor < low < high``."""
        out = dict(self.ranges)
        for name, value in ranges.items():
            if name not in out:
                raise LinterpError(
                    f"ranges of {self.name!r} take {', '.join(out)}; got {name!r}", param="ranges"
                )
            lo, hi = (float(v) for v in value)
            floor = self.floors.get(name, 0.0)
            if not (floor < lo < hi):
                raise LinterpError(
                    f"range {self.name}.{name} must be [low, high] with {floor:g} < low < high; "
                    f"got {[lo, hi]}",
                    param="ranges",
                )
            out[name] = (lo, hi)
        return out


# module-level functions, not lambdas: a family is pickled to every worker
def _li_columns(p: int) -> list[str]:
    return [f"r{i + 1}" for i in range(p + 1)]


def _vfo_columns(p: int) -> list[str]:
    return ["k_p", "ka_over_kp"]


def _kanayama_columns(p: int) -> list[str]:
    return ["K_x", "K_y", "K_theta"]


def _li_sample(rng: np.random.Generator, n: int, p: int, ranges: Mapping[str, Range]):
    lo, hi = ranges["roots"]
    return roots_from_uniform(rng, n, p, lo, hi)


def _li_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    # eqs. (26)–(27) generalised: k = Π r_i and K_1..K_p from the triangular system
    return LinearInterpolation.from_roots(
        draws, Ts, v_law=options.get("v_law", "lsq"), theta_ref0=options.get("theta_ref0", "state")
    )


def _uniform_columns(rng: np.random.Generator, n: int, p: int, ranges: Mapping[str, Range]):
    # one column after the other, each n draws: the columns do not interleave
    return np.stack([rng.uniform(lo, hi, size=n) for lo, hi in ranges.values()], axis=1)


def _vfo_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return VFO(draws[:, 0], draws[:, 0] * draws[:, 1], Ts)


def _kanayama_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return Kanayama(draws[:, 0], draws[:, 1], draws[:, 2], Ts)


LI = ControllerFamily(
    name="li",
    description="linear-interpolation controller with p integrators (roots r_i ~ U(a, b))",
    draw_columns=_li_columns,
    sample=_li_sample,
    build=_li_build,
    ranges={"roots": (0.88, 0.99)},
)


def _pair_columns(p: int) -> list[str]:
    if p < 1:
        raise LinterpError(
            f"a complex-conjugate root pair (`complex_pair`) needs `p` >= 1; got {p}", param="p"
        )
    return [*(f"r{i + 1}" for i in range(p - 1)), "rho", "phi"]


def _pair_sample(rng: np.random.Generator, n: int, p: int, ranges: Mapping[str, Range]):
    lo, hi = ranges["roots"]
    return np.concatenate(
        [roots_from_uniform(rng, n, p - 1, lo, hi) if p > 1 else np.empty((n, 0)),
         rng.uniform(lo, hi, size=(n, 1)), rng.uniform(0.0, np.pi, size=(n, 1))], axis=1,
    )  # fmt: skip


def _pair_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    k, K = gains_from_pair(draws[:, : p - 1], draws[:, p - 1], draws[:, p], Ts)
    return LinearInterpolation(
        k=k, K=K, Ts=Ts, v_law=options.get("v_law", "lsq"),
        theta_ref0=options.get("theta_ref0", "state"),
    )  # fmt: skip


# Not in FAMILIES: the same controller as LI (name "li", same gains and files), with
# p − 1 real roots and one complex-conjugate pair ρe^{±iφ}, ρ in the roots' range and
# φ ∈ (0, π). The paper samples real roots only (Sec. 4.1); eq. (22) asks only |r_i| < 1.
LI_PAIR = ControllerFamily(
    name="li",
    description="linear-interpolation controller, p − 1 real roots and a complex pair ρe^{±iφ}",
    draw_columns=_pair_columns,
    sample=_pair_sample,
    build=_pair_build,
    ranges={"roots": (0.88, 0.99)},
    stream=3,
)

# Ts = 0.1 s bounds the useful gains: k_p·Ts and K_x·Ts stay ≤ 0.5 so the sampled loop
# keeps its continuous-time behaviour; the upper K_y, K_theta ends are several times
# Kanayama et al.'s critically damped K_y = K_θ²/4.
VFO_FAMILY = ControllerFamily(
    name="vfo",
    description="VFO tracking (Michałek & Kozłowski 2010): k_p ~ U, k_a = k_p·U(ratio)",
    draw_columns=_vfo_columns,
    sample=_uniform_columns,
    build=_vfo_build,
    ranges={"k_p": (0.1, 5.0), "ka_over_kp": (1.1, 4.0)},
    floors={"ka_over_kp": 1.0},
    units={"k_p": "1/s", "ka_over_kp": ""},
    stream=1,
    uses_p=False,
    uses_v_law=False,
)
KANAYAMA = ControllerFamily(
    name="kanayama",
    description="Kanayama et al. (1990): K_x, K_y, K_theta ~ U",
    draw_columns=_kanayama_columns,
    sample=_uniform_columns,
    build=_kanayama_build,
    ranges={"K_x": (0.1, 5.0), "K_y": (0.1, 50.0), "K_theta": (0.1, 10.0)},
    units={"K_x": "1/s", "K_y": "1/m²", "K_theta": "1/m"},
    stream=2,
    uses_p=False,
    uses_v_law=False,
)


def _ramsete_columns(p: int) -> list[str]:
    return ["b", "zeta"]


def _ramsete_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return Ramsete(draws[:, 0], draws[:, 1], Ts)


def _ltvlqr_columns(p: int) -> list[str]:
    return list(LQR_DEFAULTS)


def _ltvlqr_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return LTVLQR(*(draws[:, j] for j in range(5)), Ts)


# WPILib's RamseteController: b > 0 and ζ in (0, 1), defaults 2.0 and 0.7; the ranges
# span a decade and more around them (docs/trackers.md).
RAMSETE_FAMILY = ControllerFamily(
    name="ramsete",
    description="RAMSETE (WPILib RamseteController): b, zeta ~ U",
    draw_columns=_ramsete_columns,
    sample=_uniform_columns,
    build=_ramsete_build,
    ranges={"b": (0.2, 20.0), "zeta": (0.05, 1.0)},
    units={"b": "rad²/m²", "zeta": "1/rad"},
    stream=4,
    uses_p=False,
    uses_v_law=False,
)
# WPILib's LTVUnicycleController: Bryson's rule from the tolerances, defaults
# (0.0625 m, 0.125 m, 2.0 rad; 1.0 m/s, 2.0 rad/s); each range holds its default.
LTVLQR_FAMILY = ControllerFamily(
    name="ltvlqr",
    description="LTV-LQR on the robot-frame error (WPILib LTVUnicycleController): tolerances ~ U",
    draw_columns=_ltvlqr_columns,
    sample=_uniform_columns,
    build=_ltvlqr_build,
    ranges={
        "q_x": (0.01, 1.0),
        "q_y": (0.01, 1.0),
        "q_heading": (0.1, 4.0),
        "r_v": (0.1, 4.0),
        "r_omega": (0.1, 8.0),
    },  # fmt: skip
    units={"q_x": "m", "q_y": "m", "q_heading": "rad", "r_v": "m/s", "r_omega": "rad/s"},
    stream=5,
    uses_p=False,
    uses_v_law=False,
)


def _stanley_columns(p: int) -> list[str]:
    return ["k_e", "k_s", "k_h", "d"]


def _stanley_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return Stanley(draws[:, 0], draws[:, 1], draws[:, 2], draws[:, 3], Ts)


# Stanley for a unicycle (linterp's adaptation of Hoffmann et al. 2007): d may be 0 (the
# axle itself), so its floor lies just below 0; Stanley refuses d < 0 with its message.
STANLEY_FAMILY = ControllerFamily(
    name="stanley",
    description="Stanley path follower for a unicycle: k_e, k_s, k_h, d ~ U",
    draw_columns=_stanley_columns,
    sample=_uniform_columns,
    build=_stanley_build,
    ranges={"k_e": (0.1, 10.0), "k_s": (0.05, 2.0), "k_h": (0.5, 10.0), "d": (0.0, 0.5)},
    floors={"d": -1e-12},
    units={"k_e": "1/s", "k_s": "m/s", "k_h": "1/s", "d": "m"},
    stream=6,
    uses_p=False,
    uses_v_law=False,
)


def _pursuit_columns(p: int) -> list[str]:
    return ["lookahead_dist"]


def _pursuit_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    rest = {k: v for k, v in RPP_DEFAULTS.items() if k != "lookahead_dist"}
    return PurePursuit(lookahead_dist=draws[:, 0], **rest, Ts=Ts)


_RPP_TUNED = [k for k in RPP_DEFAULTS if k != "lookahead_dist"]


def _rpp_columns(p: int) -> list[str]:
    return list(_RPP_TUNED)


def _rpp_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return PurePursuit.regulated(Ts, **{k: draws[:, j] for j, k in enumerate(_RPP_TUNED)})


# Plain pure pursuit: Nav2's RPP with every regulation off; only its fixed lookahead.
PURSUIT_FAMILY = ControllerFamily(
    name="pursuit",
    description="pure pursuit (Nav2 RPP with every regulation off): lookahead_dist ~ U",
    draw_columns=_pursuit_columns,
    sample=_uniform_columns,
    build=_pursuit_build,
    ranges={"lookahead_dist": (0.1, 2.0)},
    units={"lookahead_dist": "m"},
    stream=7,
    uses_p=False,
    uses_v_law=False,
)
# Nav2's RegulatedPurePursuitController, every regulation on (no costmap here: no cost
# regulation); each range holds Nav2's default.
RPP_FAMILY = ControllerFamily(
    name="rpp",
    description="Regulated Pure Pursuit (Macenski et al. 2023, Nav2): its 7 parameters ~ U",
    draw_columns=_rpp_columns,
    sample=_uniform_columns,
    build=_rpp_build,
    ranges={
        "lookahead_time": (0.3, 4.0),
        "min_lookahead_dist": (0.1, 1.0),
        "max_lookahead_dist": (0.3, 3.0),
        "regulated_linear_scaling_min_radius": (0.1, 3.0),
        "regulated_linear_scaling_min_speed": (0.02, 0.5),
        "rotate_to_heading_min_angle": (0.2, 3.0),
        "rotate_to_heading_angular_vel": (0.3, 3.0),
    },  # fmt: skip
    units={
        "lookahead_time": "s",
        "min_lookahead_dist": "m",
        "max_lookahead_dist": "m",
        "regulated_linear_scaling_min_radius": "m",
        "regulated_linear_scaling_min_speed": "m/s",
        "rotate_to_heading_min_angle": "rad",
        "rotate_to_heading_angular_vel": "rad/s",
    },  # fmt: skip
    stream=8,
    uses_p=False,
    uses_v_law=False,
)


def _ltvmpc_build(draws: np.ndarray, p: int, Ts: float, options: Mapping[str, object]):
    return LTVMPC(*(draws[:, j] for j in range(5)), Ts)


# LTV-MPC with 1.5 s of preview (15 samples at 0.1 s), the Pioneer's limits of Sec. 5 as
# constraints, the same Bryson tolerances as LTV-LQR; needs the 'mpc' extra (OSQP).
LTVMPC_FAMILY = ControllerFamily(
    name="ltvmpc",
    description="LTV-MPC with preview (OSQP): Bryson tolerances ~ U, as ltvlqr",
    draw_columns=_ltvlqr_columns,
    sample=_uniform_columns,
    build=_ltvmpc_build,
    ranges=dict(LTVLQR_FAMILY.ranges),
    units=dict(LTVLQR_FAMILY.units),
    stream=9,
    uses_p=False,
    uses_v_law=False,
)

FAMILIES: dict[str, ControllerFamily] = {
    f.name: f
    for f in (
        LI,
        VFO_FAMILY,
        KANAYAMA,
        RAMSETE_FAMILY,
        LTVLQR_FAMILY,
        STANLEY_FAMILY,
        PURSUIT_FAMILY,
        RPP_FAMILY,
        LTVMPC_FAMILY,
    )  # fmt: skip
}


def family(name: str | ControllerFamily) -> ControllerFamily:
    """A built-in family by name (a :class:`ControllerFamily` is returned as it is)."""
    if isinstance(name, ControllerFamily):
        return name
    try:
        return FAMILIES[name]
    except KeyError:
        raise LinterpError(
            f"controller must be one of {', '.join(FAMILIES)}; got {name!r}", param="controller"
        ) from None
