"""Monte Carlo tuning: the resolved run spec, sampling, chunk plans, backends, checkpoints."""

from ..io.checkpoints import Checkpoint, CheckpointRequest, ChunkPlan
from .backends import BACKENDS, ChunkFailed, map_chunks
from .montecarlo import TuneResult, parse_p, run_tune, tune
from .plan import default_chunk_size
from .sampling import draw, run_chunk, seed_sequence
from .spec import MAX_P, RunSpec, resolve_run

__all__ = [
    "BACKENDS",
    "MAX_P",
    "Checkpoint",
    "CheckpointRequest",
    "ChunkFailed",
    "ChunkPlan",
    "RunSpec",
    "TuneResult",
    "default_chunk_size",
    "draw",
    "map_chunks",
    "parse_p",
    "resolve_run",
    "run_chunk",
    "run_tune",
    "seed_sequence",
    "tune",
]
