"""``replay``: one scenario of a scenario set rebuilt and run with one row of a gains file."""

from __future__ import annotations

from pathlib import Path

__all__ = ["replay"]


def replay(
    *,
    gains: str | Path,
    scenario_set: str,
    scenario: int,
    sim: int | None = None,
    seed: int = 0,
    stream: str = "validation",
    reach_distance: float = 0.05,
    out: str | Path | None = None,
):
    """Scenario ``scenario`` of ``stream`` (``validation``: the scenarios of ``linterp
    validate``, ``tuning``: those of ``linterp robust``) of ``scenario_set`` with ``seed``,
    rebuilt from its own SeedSequence, run with row ``sim`` of ``gains`` (default the
    best, as ``validate`` takes it). Its costs are the validation table's row ``scenario``.
    With ``out``, the per-step table is written there. Returns the
    :class:`~linterp.tuning.replay.Replay` and the table's path (or None)."""
    from ..errors import LinterpError
    from ..io.results import write_run
    from ..tuning.replay import replay_scenarios

    if scenario < 0:
        raise LinterpError(f"scenario must be an integer >= 0; got {scenario}", param="scenario")
    if seed < 0:
        raise LinterpError(f"seed must be an integer >= 0; got {seed}", param="seed")
    (rep,) = replay_scenarios(gains, scenario_set, [scenario], sim=sim, seed=seed,
                              stream=stream, reach_distance=reach_distance)  # fmt: skip
    return rep, (write_run(rep.result, out) if out is not None else None)
