"""``linterp.simulate``: the public closed loop, compiled where it can be."""

from __future__ import annotations

from .loop import closed_loop

__all__ = ["simulate"]


def simulate(
    controller,
    plant,
    reference,
    pose0,
    n_steps: int | None = None,
    *,
    speeds0=None,
    record: bool = True,
    window=None,
    divergence_distance: float = 10.0,
    on_step=None,
    saturation=None,
    threads: int | None = None,
):
    """Run ``controller.batch`` closed loops for ``n_steps`` sampling periods.

    The arguments and the :class:`~linterp.core.engine.SimulationResult` are those of the
    numpy reference :func:`linterp.core.engine.simulate` (which documents them); this
    runs the compiled closed loop of :mod:`linterp.native` wherever it covers the
    controller and the plant (the same numbers to round-off: docs/compiled-loop.md), on
    ``threads`` threads (default 1; the result does not depend on it). With ``on_step``,
    a controller or plant the compiled loop does not cover, or without the extension,
    the numpy engine runs.
    """
    return closed_loop(
        controller, plant, reference, pose0, n_steps, speeds0=speeds0, record=record,
        window=window, divergence_distance=divergence_distance, on_step=on_step,
        saturation=saturation, threads=threads,
    )  # fmt: skip
