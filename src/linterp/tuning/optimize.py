"""Optimisers beyond random sampling: scrambled Sobol, CMA-ES and TPE in root space.

The paper tunes by random search (Sec. 4.1): n root vectors r_i ~ U(a, b), keep the
best. This module runs the same evaluation (one scenario, or candidates × scenarios of a
scenario set) under other search methods, with a fixed **budget** of candidates:

* ``random`` — the paper's draws (:func:`~linterp.tuning.sampling.draw_rows`, the very
  rows ``linterp tune`` draws), in order;
* ``sobol`` — scrambled Sobol points (``scipy.stats.qmc.Sobol``), in order;
* ``cmaes`` — CMA-ES (the ``cmaes`` library) with ask/tell, each generation evaluated as
  one vectorised batch, IPOP restarts (population doubled) when it converges early;
* ``tpe`` — Optuna's TPE sampler, asked and told one batch at a time.

**Search space.** Each method proposes u in the unit cube; a candidate is the box
point low + (high − low)·u, kept strictly inside the open box. CMA-ES searches an
unconstrained z and maps it with the logistic function u = 1/(1 + e^{−z}), so every
candidate it proposes is a valid root vector. The real roots are sorted, because the
gains of eqs. (26)–(27) are symmetric in the roots: a permutation is the same controller.
With a complex-conjugate pair (:data:`~linterp.core.families.LI_PAIR`) the candidate is
(r_1..r_{p−1}, ρ, φ), with ρ in the root box and φ ∈ (0, π).

**Reproducibility.** Every method runs in the parent process, from its own stream
``SeedSequence(seed, spawn_key=(p, stream, OPT_TAG, method))``; only the evaluation of a
batch is spread over workers, and every candidate's cost is computed on its own, so a
history depends on ``seed`` only, never on ``jobs`` or chunking. Optuna's sampler is
seeded from that stream, asked and told in a fixed order, in one process.

**Infeasible candidates** (a diverged run, a scenario never reached) keep their +inf
cost in every table; the optimisers are told :data:`PENALTY` instead, times
(1 + the share of scenarios the candidate fails) when the evaluation reports it (a
scenario set). CMA-ES and TPE only rank the costs, so any value above every finite cost
works, and the graded penalty still ranks infeasible candidates: the search moves towards
the feasible region instead of drifting on a flat plateau (in the open root box most of
the space fails some scenario of the ``robust`` set).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._choices import METHODS, OPEN_EPS, ROOT_BOXES
from ..core.families import ControllerFamily
from ..errors import LinterpError

__all__ = [
    "METHODS",
    "ROOT_BOXES",
    "OPEN_EPS",
    "PENALTY",
    "SearchSpace",
    "search_space",
    "method_seed",
    "optimise",
    "Trace",
    "check_method",
    "told",
]

PENALTY = 1e10  # told for an infinite cost; the costs here are at most ~1e5
_OPT_TAG = 0x6F7074  # "opt"
_METHOD_KEY = {name: i for i, name in enumerate(METHODS)}
TPE_BATCH = 8
TPE_STARTUP = 10


def check_method(method: str) -> str:
    if method not in METHODS:
        raise LinterpError(
            f"method must be one of {', '.join(METHODS)}; got {method!r}", param="method"
        )
    return method


@dataclass(frozen=True)
class SearchSpace:
    """The candidates' box: ``columns`` with bounds ``low``/``high``; the first
    ``sorted_columns`` of them (the real roots) are sorted in every candidate."""

    columns: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    sorted_columns: int = 0

    @property
    def dim(self) -> int:
        return len(self.columns)

    def to_draws(self, u: np.ndarray) -> np.ndarray:
        """Unit-cube points (m, dim) → candidates strictly inside the open box."""
        u = np.asarray(u, dtype=float).reshape(-1, self.dim)
        x = self.low + (self.high - self.low) * u
        x = np.clip(x, np.nextafter(self.low, self.high), np.nextafter(self.high, self.low))
        k = self.sorted_columns
        if k > 1:
            x[:, :k] = np.sort(x[:, :k], axis=1)
        return x


def search_space(fam: ControllerFamily, p: int, ranges: dict) -> SearchSpace:
    """The search box of a family: the root box for LI (and φ ∈ (0, π) for a complex pair),
    the family's gain ranges for the baselines."""
    cols = tuple(fam.draw_columns(p))
    if "roots" in ranges:  # LI or LI with a complex pair
        lo, hi = ranges["roots"]
        bounds = [(0.0, math.pi) if c == "phi" else (lo, hi) for c in cols]
        n_sorted = sum(c[:1] == "r" and c[1:].isdigit() for c in cols)
    else:
        bounds = [ranges[c] for c in cols]
        n_sorted = 0
    low, high = (np.array(b, dtype=float) for b in zip(*bounds, strict=True))
    return SearchSpace(cols, low, high, n_sorted)


def method_seed(seed: int, p: int, stream: int, method: str) -> np.random.SeedSequence:
    """The stream of one method's search (the draws of ``random`` are tuning's own)."""
    return np.random.SeedSequence(seed, spawn_key=(p, stream, _OPT_TAG, _METHOD_KEY[method]))


# ----------------------------------------------------------------------------- samplers


class _Rows:
    """``random``: the paper's draws, rows [used, used + m) of the run's stream."""

    def __init__(self, rows: Callable[[int, int], np.ndarray], budget: int):
        self.rows, self.used, self.batch = rows, 0, budget

    def ask(self, m: int) -> np.ndarray:
        out = self.rows(self.used, self.used + m)
        self.used += m
        return out

    def tell(self, draws, values) -> None:
        pass


class _Sobol:
    """Scrambled Sobol points in order (a prefix of one sequence of 2^⌈log2 B⌉ points)."""

    def __init__(self, space: SearchSpace, ss, budget: int):
        from scipy.stats import qmc

        engine = qmc.Sobol(space.dim, scramble=True, seed=np.random.default_rng(ss))
        self.u = engine.random_base2(max(0, math.ceil(math.log2(budget))))[:budget]
        self.space, self.used, self.batch = space, 0, budget

    def ask(self, m: int) -> np.ndarray:
        u = self.u[self.used : self.used + m]
        self.used += m
        return self.space.to_draws(u)

    def tell(self, draws, values) -> None:
        pass


class _CMA:
    """CMA-ES on z ∈ R^dim with u = logistic(z); IPOP restart when it stops early."""

    def __init__(self, space: SearchSpace, ss, population: int | None = None):
        self.space, self.rng = space, np.random.default_rng(ss)
        self.population = population
        self._start(np.zeros(space.dim))

    def _start(self, mean: np.ndarray) -> None:
        from cmaes import CMA

        seed = int(self.rng.integers(2**31 - 1))
        self.cma = CMA(mean=mean, sigma=1.0, seed=seed, population_size=self.population)
        self.batch = self.cma.population_size

    def ask(self, m: int) -> np.ndarray:
        self.z = np.array([self.cma.ask() for _ in range(m)])
        from scipy.special import expit

        return self.space.to_draws(expit(self.z))

    def tell(self, draws, values) -> None:
        if len(self.z) < self.batch:  # the budget's last, partial generation
            return
        self.cma.tell(list(zip(self.z, values, strict=True)))
        if self.cma.should_stop():
            self.population = 2 * self.batch
            self._start(self.rng.uniform(-2.0, 2.0, self.space.dim))


class _TPE:
    """Optuna's TPE over the unit cube, one batch of asks, then one batch of tells."""

    def __init__(self, space: SearchSpace, ss):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        seed = int(np.random.default_rng(ss).integers(2**31 - 1))
        with warnings.catch_warnings():  # multivariate TPE is flagged experimental
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            sampler = optuna.samplers.TPESampler(
                seed=seed, multivariate=True, n_startup_trials=TPE_STARTUP
            )
        self.study = optuna.create_study(sampler=sampler, direction="minimize")
        self.space, self.batch = space, TPE_BATCH

    def ask(self, m: int) -> np.ndarray:
        self.trials = [self.study.ask() for _ in range(m)]
        u = [[t.suggest_float(f"u{i}", 0.0, 1.0) for i in range(self.space.dim)]
             for t in self.trials]  # fmt: skip
        return self.space.to_draws(np.array(u))

    def tell(self, draws, values) -> None:
        for t, v in zip(self.trials, values, strict=True):
            self.study.tell(t, float(v))


def _sampler(method, space, ss, budget, rows, population):
    if method == "random":
        if rows is None:
            raise LinterpError("method random needs the run's draws", param="method")
        return _Rows(rows, budget)
    if method == "sobol":
        return _Sobol(space, ss, budget)
    extra = {"cmaes": "cmaes", "tpe": "optuna"}[method]
    try:
        return _CMA(space, ss, population) if method == "cmaes" else _TPE(space, ss)
    except ImportError:
        raise LinterpError(
            f"method {method} needs {extra}: pip install 'linterp[{extra}]'", param="method"
        ) from None


# ----------------------------------------------------------------------------- the loop


def told(cols: dict) -> np.ndarray:
    """What the search is told: the cost, or for an infeasible candidate PENALTY graded
    by its ``infeasible_share`` (0 when the evaluation gives none)."""
    cost = np.asarray(cols["cost"], dtype=float)
    share = np.asarray(cols.get("infeasible_share", np.zeros_like(cost)), dtype=float)
    return np.where(np.isfinite(cost), cost, PENALTY * (1.0 + share))


@dataclass
class Trace:
    """What a search evaluated, in order: candidate c is row c of every array."""

    method: str
    draws: np.ndarray  # (B, dim)
    batch: np.ndarray  # (B,) generation / batch of each candidate
    columns: dict  # what ``evaluate`` returned, concatenated (``cost`` among them)

    @property
    def cost(self) -> np.ndarray:
        return self.columns["cost"]

    @property
    def best_so_far(self) -> np.ndarray:
        return np.minimum.accumulate(self.cost)


def optimise(
    method: str,
    space: SearchSpace,
    evaluate: Callable[[np.ndarray], dict],
    budget: int,
    ss: np.random.SeedSequence,
    *,
    rows: Callable[[int, int], np.ndarray] | None = None,
    population: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Trace:
    """Spend ``budget`` candidates on ``method``; ``evaluate(draws)`` returns a dict of
    per-candidate arrays with the objective under ``cost`` (+inf when infeasible).
    ``progress(k)``, if given, hears the candidates evaluated so far after each batch."""
    check_method(method)
    sampler = _sampler(method, space, ss, budget, rows, population)
    draws, batches, parts, used, b = [], [], [], 0, 0
    while used < budget:
        m = min(sampler.batch, budget - used)
        x = sampler.ask(m)
        cols = evaluate(x)
        sampler.tell(x, told(cols))
        draws.append(x)
        batches.append(np.full(m, b, dtype=np.int64))
        parts.append(cols)
        used, b = used + m, b + 1
        if progress is not None:
            progress(used)
    columns = {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}
    return Trace(method, np.concatenate(draws), np.concatenate(batches), columns)
