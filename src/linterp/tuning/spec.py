"""The resolved run spec: everything a tuning run is, decided once, before any work.

:func:`resolve_run` takes a validated config plus the caller's overrides (``n``, ``seed``,
``v_law``, ``jobs`` …; ``None`` means "the config's value") and returns a frozen
:class:`RunSpec`. Every layer below reads that object: the sampler, the chunk plan, the
backends, the checkpoints and the results metadata. Nothing re-reads the raw config,
and the run's identity — what a checkpoint must match to be resumed — is built here,
once.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._choices import MAX_P, V_LAWS
from ..core.families import ControllerFamily, family
from ..errors import LinterpError, bad_value
from ..scenario.config import Config
from ..scenario.scenario import Scenario
from .backends import CONNECT_TIMEOUT_S, check_backend, local_workers
from .plan import ChunkPlan, check_count, default_chunk_size

__all__ = ["MAX_N", "MAX_P", "RunSpec", "resolve_run"]

# simulations per p: the real bound is where the table goes, checked against the machine
# (in memory: run_tune's check_table_memory; on disk: tuning.stream.check_table_disk, for
# `linterp tune`); this only keeps the numbers sane
MAX_N = 10**12


@dataclass(frozen=True)
class RunSpec:
    """One tuning run for one p: the scenario, the family and how the work is split."""

    config: Config
    scenario: Scenario
    family: ControllerFamily
    p: int
    v_law: str
    theta_ref0: str
    n: int
    seed: int
    ranges: dict
    plan: ChunkPlan
    chunk_size_explicit: bool = False
    backend: str = "loky"
    jobs: int = 2
    scheduler: str | None = None
    connect_timeout: float = CONNECT_TIMEOUT_S  # s, for the Dask scheduler and its workers

    @property
    def Ts(self) -> float:
        return self.scenario.Ts

    @property
    def controller(self) -> str:
        return self.family.name

    @property
    def draw_columns(self) -> list[str]:
        return self.family.draw_columns(self.p)

    @property
    def options(self) -> dict:
        """What ``family.build`` needs besides the draws."""
        return {"v_law": self.v_law, "theta_ref0": self.theta_ref0}

    def identity(self) -> dict:
        """What makes two runs the same run (a checkpoint must match it to be resumed)."""
        return {
            "config": self.config.data,
            "seed": self.seed,
            "p": self.p,
            "n": self.n,
            "v_law": self.v_law,
            "controller": self.controller,
        }


def _ranges(cfg: Config, fam: ControllerFamily) -> dict:
    if fam.name == "li":
        given = {"roots": (cfg.get("tuning.root_low"), cfg.get("tuning.root_high"))}
    else:
        given = {k: cfg.get(f"tuning.{fam.name}.{k}") for k in fam.ranges}
    return fam.check_ranges({k: v for k, v in given.items() if v is not None})


def _v_law(fam: ControllerFamily, p: int, v_law: str, given: str | None) -> str:
    """The run's V law; a family without integrators takes p = 0 only, and one without a
    V law records ``"none"`` (an explicit ``v_law`` for it is refused)."""
    if not fam.uses_p and p != 0:
        raise bad_value("p", f"0 for controller {fam.name} (it has no integrators)", p)
    if not fam.uses_v_law:
        if given is not None:
            raise LinterpError(
                f"v_law applies to the li controller only; controller {fam.name} has no "
                f"V law (got {given!r})",
                param="v_law",
            )
        return "none"
    if v_law not in V_LAWS:
        raise bad_value("v_law", f"one of {', '.join(V_LAWS)}", v_law)
    return v_law


def resolve_run(
    cfg: Config,
    p: int,
    *,
    n: int | None = None,
    seed: int | None = None,
    v_law: str | None = None,
    controller: str | ControllerFamily | None = None,
    jobs: int = 2,
    chunk_size: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    connect_timeout: float = CONNECT_TIMEOUT_S,
) -> RunSpec:
    """The :class:`RunSpec` of ``cfg`` with the given overrides, every value checked."""
    p = check_count("p", p, 0, MAX_P)
    n = check_count("n", cfg.get("tuning.n") if n is None else n, 1, MAX_N)
    seed = check_count("seed", cfg.get("tuning.seed") if seed is None else seed, 0)
    if seed >= 2**63:  # the tables store it as int64 (the history's seed column)
        raise LinterpError(f"seed must be an integer >= 0 and < 2^63; got {seed}", param="seed")
    fam = family(cfg.get("controller.name") if controller is None else controller)
    v_law = _v_law(fam, p, cfg.get("controller.v_law") if v_law is None else v_law, v_law)
    jobs = check_count("jobs", jobs)
    check_backend(backend, jobs, scheduler)
    jobs = local_workers(backend, jobs)  # one worker per core at most
    if not (isinstance(connect_timeout, int | float) and 0 < connect_timeout <= 3600):
        raise bad_value("connect_timeout", "a number of seconds in (0, 3600]", connect_timeout)
    fam.draw_columns(p)  # the family checks p here (the complex-pair one needs p >= 1)
    explicit = chunk_size if chunk_size is not None else cfg.get("tuning.chunk_size")
    size = default_chunk_size(n, jobs) if explicit is None else check_count("chunk_size", explicit)
    return RunSpec(
        config=cfg,
        scenario=Scenario.from_config(cfg),  # a bad scenario fails here, not in a worker
        family=fam,
        p=p,
        v_law=v_law,
        theta_ref0=cfg.get("controller.theta_ref0"),
        n=n,
        seed=seed,
        ranges=_ranges(cfg, fam),
        plan=ChunkPlan(n, size),
        chunk_size_explicit=explicit is not None,
        backend=backend,
        jobs=jobs,
        scheduler=scheduler,
        connect_timeout=float(connect_timeout),
    )
