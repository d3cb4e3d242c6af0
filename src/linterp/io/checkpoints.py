"""Chunked checkpoints of a tuning run on disk: chunk plan, manifest, part files.

A run's chunks (its :class:`ChunkPlan`) are written by the parent, each as
``part-NNNNN.parquet`` in the checkpoint directory (temporary file, then ``os.replace``,
so a killed run leaves whole parts or none), next to ``manifest.json`` which records the
run's identity (:meth:`~linterp.tuning.spec.RunSpec.identity`): the config hash (and the
resolved config, to name the keys that differ), seed, p, n, v-law, controller and the
chunk plan.

A resume reopens the directory, refuses a manifest that describes a different run
(naming what differs), verifies every part (row count, config hash, chunk bounds, sim
indices and the draws, which the parent redraws from the seed) and keeps only the
verified ones. Because every random number is drawn from the seed, a resumed run's table
is identical, row for row and bit for bit, to an uninterrupted one. The scheduler that
runs the missing chunks is :mod:`linterp.tuning.scheduler`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _arrow
from .._files import atomic_path
from ..errors import LinterpError, WriteFailed, check_count
from .names import MANIFEST, part_name

__all__ = [
    "FORMAT",
    "MANIFEST",
    "Checkpoint",
    "CheckpointRequest",
    "ChunkPlan",
    "config_hash",
    "content_hash",
]

FORMAT = "linterp-tune-checkpoint/1"
_PART_META = b"linterp_checkpoint"
_IDENTITY_KEYS = ("seed", "p", "n", "v_law", "controller")


def config_hash(config: dict) -> str:
    """SHA-256 of the resolved config as canonical JSON (sorted keys, no whitespace)."""
    blob = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    with atomic_path(path, wrap_errors=False) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def content_hash(table) -> str:
    """SHA-256 of a part's columns: names, types and values, in stored order."""
    h = hashlib.sha256()
    for name in table.column_names:
        col = table.column(name)
        values = np.ascontiguousarray(_arrow.to_numpy(col))
        h.update(f"{name}:{col.type}:{values.size};".encode())
        h.update(values.tobytes())
    return h.hexdigest()


def _unlink_quiet(path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _describe_differences(old: dict, new: dict) -> list[str]:
    """Human names of what differs between two manifests' identities."""
    out = []
    for key in _IDENTITY_KEYS:
        if old.get(key) != new.get(key):
            out.append(f"{key} (checkpoint {old.get(key)!r}, now {new.get(key)!r})")
    if old.get("config_hash") != new.get("config_hash"):
        keys = _diff_keys(old.get("config", {}), new.get("config", {}))
        named = ", ".join(keys[:5]) + (" …" if len(keys) > 5 else "")
        out.append(f"config ({named or 'hash ' + str(old.get('config_hash'))[:12]})")
    return out


def _diff_keys(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys = []
        for k in sorted(set(a) | set(b), key=str):
            keys += _diff_keys(a.get(k), b.get(k), f"{prefix}{k}.")
        return keys
    return [] if a == b else [prefix.rstrip(".")]


@dataclass(frozen=True)
class ChunkPlan:
    """Sims ``[lo, hi)`` of each chunk: consecutive, ``chunk_size`` each, the last one shorter.

    How a run of n simulations is cut is recorded in its checkpoint's manifest; every
    simulation of a batch is independent and every random number comes from the seed, so
    the chunking changes only the wall time, never a bit of the results.
    """

    n: int
    chunk_size: int

    def __post_init__(self):
        check_count("n", self.n)
        check_count("chunk_size", self.chunk_size)

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.n / self.chunk_size)

    def bounds(self, index: int) -> tuple[int, int]:
        lo = index * self.chunk_size
        return lo, min(self.n, lo + self.chunk_size)

    def __iter__(self):
        return (self.bounds(i) for i in range(self.n_chunks))

    def to_json(self) -> dict:
        return {"n": self.n, "chunk_size": self.chunk_size, "n_chunks": self.n_chunks}

    @classmethod
    def from_json(cls, d: dict) -> ChunkPlan:
        return cls(int(d["n"]), int(d["chunk_size"]))


class Checkpoint:
    """One run's checkpoint directory. Create with :meth:`open`."""

    def __init__(self, directory: Path, manifest: dict, created: bool = False):
        self.directory = Path(directory)
        self.manifest = manifest
        self.plan = ChunkPlan.from_json(manifest["chunk_plan"])
        self.created = created  # this run made the directory (a fresh start)

    def discard_if_empty(self) -> None:
        """Remove a directory this run created if it holds no part: a run that failed
        before its first chunk leaves nothing behind (and nothing to resume)."""
        if self.created and not any(self.directory.glob("part-*.parquet")):
            for f in self.directory.iterdir():
                _unlink_quiet(f)
            with contextlib.suppress(OSError):
                self.directory.rmdir()

    # ---- opening -----------------------------------------------------------------
    @classmethod
    def open(
        cls,
        directory: str | Path,
        identity: dict,
        plan: ChunkPlan,
        *,
        resume: bool,
        chunk_size_explicit: bool = False,
        create: bool = True,
    ) -> Checkpoint | None:
        """Start a new checkpoint or, with ``resume``, reopen a matching one.

        A fresh start refuses a directory that already holds a manifest (an unfinished
        run the user may want to resume); a resume refuses a manifest of a different run,
        naming what differs. Resuming a directory without a manifest starts fresh (the
        run died before writing anything). On resume the stored chunk plan is kept, so
        the number of jobs may change freely; an explicit different chunk size is
        refused. With ``create=False`` a missing manifest gives None and nothing is
        written (to check a run up front).
        """
        directory = Path(directory)
        if plan.n != identity["n"]:
            raise LinterpError(f"chunk plan covers {plan.n} sims but n = {identity['n']}")
        new = {
            "format": FORMAT,
            "config_hash": config_hash(identity["config"]),
            **identity,
            "chunk_plan": plan.to_json(),
        }
        path = directory / MANIFEST
        if path.exists():
            if not resume:
                raise LinterpError(
                    f"{directory} holds an unfinished run; pass `resume` to continue it or "
                    "delete the directory to start over",
                    param="resume",
                )
            return cls(directory, _reopen(path, new, chunk_size_explicit))
        if not create:
            return None
        made = not directory.exists()
        try:
            directory.mkdir(parents=True, exist_ok=True)
            _atomic_write_bytes(path, json.dumps(new, indent=1, default=str).encode())
        except OSError as exc:
            if made:
                Checkpoint(directory, new, created=True).discard_if_empty()
            raise WriteFailed(
                f"out: cannot write checkpoint {directory}: {exc.strerror or exc}", param="out"
            ) from None
        return cls(directory, new, created=made)

    # ---- parts ---------------------------------------------------------------------
    @property
    def hash(self) -> str:
        return self.manifest["config_hash"]

    def part_path(self, index: int) -> Path:
        return self.directory / part_name(index)

    def write_part(self, index: int, table) -> None:
        """Write chunk ``index`` (a pyarrow Table of its rows) atomically."""
        import pyarrow.parquet as pq

        lo, hi = self.plan.bounds(index)
        if table.num_rows != hi - lo:
            raise LinterpError(f"chunk {index}: {table.num_rows} rows, expected {hi - lo}")
        tab = table
        meta = dict(tab.schema.metadata or {})
        meta[_PART_META] = json.dumps(
            {
                "config_hash": self.hash,
                "chunk": index,
                "lo": lo,
                "hi": hi,
                "sha256": content_hash(tab),
            }
        ).encode()
        tab = tab.replace_schema_metadata(meta)
        path = self.part_path(index)
        try:
            with atomic_path(path, wrap_errors=False) as tmp:
                pq.write_table(tab, tmp)
        except OSError as exc:
            raise WriteFailed(
                f"out: cannot write checkpoint part {path}: {exc.strerror or exc}", param="out"
            ) from None

    def verify_part(
        self, index: int, expected_roots: np.ndarray | None = None, columns: list[str] | None = None
    ) -> str | None:
        """None if part ``index`` is a whole, matching chunk of this run, else the reason."""
        path = self.part_path(index)
        lo, hi = self.plan.bounds(index)
        try:
            tab = _arrow.read_parquet(path)
        except Exception as exc:  # truncated or foreign file: recompute it
            return f"unreadable ({type(exc).__name__})"
        try:
            meta = json.loads((tab.schema.metadata or {})[_PART_META])
        except (KeyError, ValueError):
            return "no checkpoint metadata"
        if meta.get("config_hash") != self.hash:
            return "config hash differs"
        if (meta.get("chunk"), meta.get("lo"), meta.get("hi")) != (index, lo, hi):
            return "chunk bounds differ"
        if tab.num_rows != hi - lo:
            return f"{tab.num_rows} rows, expected {hi - lo}"
        if meta.get("sha256") != content_hash(tab):
            return "content checksum differs (altered or damaged)"
        if "sim" not in tab.column_names or not np.array_equal(
            _arrow.to_numpy(tab.column("sim")), np.arange(lo, hi)
        ):
            return f"sim indices are not {lo}..{hi - 1}"
        if expected_roots is not None:
            cols = columns or [f"r{j + 1}" for j in range(np.shape(expected_roots)[1])]
            if not all(c in tab.column_names for c in cols):
                return "root columns missing"
            got = np.column_stack([_arrow.to_numpy(tab.column(c)) for c in cols])
            want = expected_roots(lo, hi) if callable(expected_roots) else expected_roots[lo:hi]
            if not np.array_equal(got, want):
                return "roots differ from the seed's"
        return None

    def scan(
        self, expected_roots: np.ndarray | None = None, columns: list[str] | None = None
    ) -> tuple[list[int], dict[int, str]]:
        """(verified chunk indices, {index: reason} of parts found but rejected).

        Rejected parts and stray temporary files are deleted so they are recomputed.
        """
        for tmp in self.directory.glob(".part-*.tmp"):
            _unlink_quiet(tmp)
        done, rejected = [], {}
        for i in range(self.plan.n_chunks):
            if not self.part_path(i).exists():
                continue
            reason = self.verify_part(i, expected_roots, columns)
            if reason is None:
                done.append(i)
            else:
                rejected[i] = reason
                _unlink_quiet(self.part_path(i))
        return done, rejected

    def read_part(self, index: int, skip: list[str]) -> dict[str, np.ndarray]:
        """A verified part's chunk columns (everything but ``skip``), in stored order."""
        tab = _arrow.read_parquet(self.part_path(index))
        return {c: _arrow.to_numpy(tab.column(c)) for c in tab.column_names if c not in skip}


def _reopen(path: Path, new: dict, chunk_size_explicit: bool) -> dict:
    """The stored manifest at ``path`` if it describes the run ``new``, else an error."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise LinterpError(f"{path}: unreadable checkpoint manifest ({exc})") from None
    if old.get("format") != FORMAT:
        raise LinterpError(f"{path}: checkpoint format {old.get('format')!r}, expected {FORMAT!r}")
    diffs = _describe_differences(old, new)
    old_size, new_size = old["chunk_plan"]["chunk_size"], new["chunk_plan"]["chunk_size"]
    if chunk_size_explicit and old_size != new_size:
        diffs.append(f"chunk_size (checkpoint {old_size}, now {new_size})")
    if diffs:
        verb = "differs" if len(diffs) == 1 else "differ"
        raise LinterpError(
            f"cannot resume {path.parent}: {'; '.join(diffs)} {verb} from the interrupted run"
        )
    return old


@dataclass(frozen=True)
class CheckpointRequest:
    """Where to checkpoint a run and whether to continue the one already there."""

    directory: Path
    resume: bool = False
