"""The margin of an optimum: the worst cost in a small ball around it, and how far along
each axis the nearest cliff is.

An optimum of the cost of eq. (25) over the roots of eqs. (26)–(27) may sit next to a
stability cliff: one small step of a root away, the closed loop diverges or its cost
jumps by orders of magnitude. :func:`margin` probes a cost function around a point:

* the **ball**: every point of the grid {−b, 0, +b}^d of relative steps (b = ``ball``,
  0.5 % by default) around the point, and the worst cost there;
* the **distance to the nearest cliff** along each axis, both ways: the smallest
  relative step in ``steps`` whose cost is not finite (diverged, never reached) or
  exceeds ``cliff_factor`` × the optimum's cost.

The optimum is **flagged** when a cliff lies inside the ball: its worst cost there is
a cliff by the same rule. docs/robust-tuning.md.

The grid has 3^d points. With ``max_ball_points`` set and 3^d above it (a tracker of
d = 7 gains would need 2187 candidates), the ball is probed at ``max_ball_points``
points instead: the centre, the 2d points ±b on each axis, and the rest corners of the
cube {−b, +b}^d drawn by ``numpy.random.default_rng(seed)``. The worst cost is then a
lower bound of the ball's worst.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import LinterpError

__all__ = ["Margin", "ball_grid", "margin", "STEPS", "table1_cost", "valid_rows"]

STEPS = np.geomspace(1e-4, 0.2, 34)  # relative steps probed along each axis


@dataclass(frozen=True)
class Margin:
    """What :func:`margin` found around ``point`` (relative distances, ∞: none found)."""

    point: tuple
    cost: float
    ball: float
    worst_in_ball: float
    worst_point: tuple
    distance: dict = field(default_factory=dict)  # axis -> (down, up) relative step
    cliff_cost: dict = field(default_factory=dict)  # axis -> (cost there down, up)
    flagged: bool = False

    def nearest(self) -> float:
        """The smallest relative distance to a cliff over every axis and direction."""
        return min((min(d) for d in self.distance.values()), default=np.inf)


def _is_cliff(c: np.ndarray, c0: float, factor: float) -> np.ndarray:
    return ~np.isfinite(c) | (c > factor * c0)


def ball_grid(d: int, ball: float, max_points: int | None = None, seed: int = 0) -> np.ndarray:
    """The relative steps probed in the ball (module docstring); the centre is a row of
    zeros. Deterministic: the same (d, ball, max_points, seed) give the same rows."""
    if max_points is None or 3**d <= max_points:
        return np.array(list(itertools.product((-ball, 0.0, ball), repeat=d)))
    if max_points < 1 + 2 * d:
        raise LinterpError(
            f"max_ball_points must be at least 1 + 2d = {1 + 2 * d}; got {max_points!r}",
            param="max_ball_points",
        )
    axes = np.vstack([-ball * np.eye(d), ball * np.eye(d)])
    corners = np.random.default_rng(seed).choice([-ball, ball], size=(max_points - 1 - 2 * d, d))
    return np.vstack([np.zeros((1, d)), axes, corners])


def margin(cost: Callable, point, *, ball: float = 0.005, cliff_factor: float = 10.0,
           steps=STEPS, names=None, max_ball_points: int | None = None,
           seed: int = 0) -> Margin:  # fmt: skip
    """The margin (module docstring) of ``point`` (d,) under ``cost``: a function of an
    (m, d) array of points giving their (m,) costs (+inf: diverged or never reached).
    ``max_ball_points`` and ``seed`` bound the ball's probe for large d."""
    x0 = np.asarray(point, dtype=float).reshape(-1)
    d = x0.size
    if not (0 < ball < 1 and cliff_factor > 1):
        raise LinterpError(
            f"ball must be in (0, 1) and cliff_factor > 1; got {ball!r}, {cliff_factor!r}",
            param="ball",
        )
    names = list(names or [f"x{j}" for j in range(d)])
    grid = ball_grid(d, ball, max_ball_points, seed)
    steps = np.asarray(steps, dtype=float)
    axis_pts = []
    for j in range(d):
        for sign in (-1.0, 1.0):
            rel = np.zeros((steps.size, d))
            rel[:, j] = sign * steps
            axis_pts.append(rel)
    rel_all = np.vstack([grid, *axis_pts])
    costs = np.asarray(cost(x0[None, :] * (1.0 + rel_all)), dtype=float)
    centre = int(np.flatnonzero((grid == 0).all(axis=1))[0])
    c0 = float(costs[centre])
    if not np.isfinite(c0):
        raise LinterpError(f"the point {x0.tolist()} has no finite cost", param="point")
    ball_costs = costs[: grid.shape[0]]
    worst = int(np.argmax(np.where(np.isfinite(ball_costs), ball_costs, np.inf)))
    distance, at = {}, {}
    k = grid.shape[0]
    for j in range(d):
        pair, cc = [], []
        for _sign in (-1.0, 1.0):
            c = costs[k : k + steps.size]
            k += steps.size
            hit = np.flatnonzero(_is_cliff(c, c0, cliff_factor))
            pair.append(float(steps[hit[0]]) if hit.size else np.inf)
            cc.append(float(c[hit[0]]) if hit.size else np.nan)
        distance[names[j]], at[names[j]] = tuple(pair), tuple(cc)
    flagged = bool(_is_cliff(ball_costs[worst : worst + 1], c0, cliff_factor)[0])
    return Margin(
        tuple(x0.tolist()), c0, ball, float(ball_costs[worst]),
        tuple((x0 * (1.0 + grid[worst])).tolist()), distance, at, flagged,
    )  # fmt: skip


def table1_cost(p: int, config="configs/table1.toml", controller=None) -> Callable:
    """The cost of eq. (25) on the Table 1 scenario (the config's: a path or a loaded
    :class:`~linterp.scenario.config.Config`) as a function of draws (m, d): the root draws
    of ``controller`` (LI, or its complex-pair family)."""
    from ..scenario.config import Config, load_config
    from .sampling import run_chunk
    from .spec import resolve_run

    cfg = config if isinstance(config, Config) else load_config(config)
    spec = resolve_run(cfg, p, controller=controller, jobs=1, backend="sequential")

    def cost(draws: np.ndarray) -> np.ndarray:
        draws = np.atleast_2d(draws)
        ok = valid_rows(spec.family, spec.p, spec.Ts, draws, spec.options)
        out = np.full(draws.shape[0], np.inf)  # outside the stable root set: a cliff
        if ok.any():
            res = run_chunk(spec, draws[ok])
            out[ok] = np.where(res["diverged_at"] >= 0, np.inf, res["cost"])
        return out

    return cost


def valid_rows(family, p: int, Ts: float, draws: np.ndarray, options=None) -> np.ndarray:
    """Per draw: whether the family builds a controller from it (roots stable, real or a
    valid complex pair); a step past the stability boundary costs +inf."""

    def ok(row) -> bool:
        try:
            family.build(row[None, :], p, Ts, options or {})
        except LinterpError:
            return False
        return True

    return np.array([ok(row) for row in np.atleast_2d(draws)], dtype=bool)
