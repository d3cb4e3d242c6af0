"""Where a run's chunks go: the one :class:`Sink` protocol, and :class:`Collect`.

The scheduler (:func:`~linterp.tuning.scheduler.run_planned`) hands every chunk of a run
to a sink, in sim order, each chunk once: ``start`` once before the first chunk, then
``add`` for chunk 0, 1, … Nothing else keeps the chunks, so a sink that writes them out
(:class:`~linterp.tuning.stream.TuneTableWriter`) keeps the memory of a run that of one
chunk, whatever n is.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from .spec import RunSpec

__all__ = ["Collect", "Sink"]


@runtime_checkable
class Sink(Protocol):
    """What receives a run's chunks."""

    def start(self, spec: RunSpec, extra: dict) -> None:
        """Called once, before the first chunk: the run's spec with its final chunk plan
        (a resume keeps the interrupted run's) and the run's extra metadata."""

    def add(self, index: int, part: dict[str, np.ndarray]) -> None:
        """Chunk ``index``'s columns (the chunk function's output), in sim order."""


class Collect:
    """The sink that keeps every chunk's columns, in sim order (:attr:`parts`)."""

    def __init__(self):
        self.parts: list[dict[str, np.ndarray]] = []
        self.spec: RunSpec | None = None
        self.extra: dict = {}

    @property
    def plan(self):
        return None if self.spec is None else self.spec.plan

    def start(self, spec: RunSpec, extra: dict) -> None:
        self.spec, self.extra = spec, extra

    def add(self, index: int, part: dict[str, np.ndarray]) -> None:
        self.parts.append(part)
