"""Chunked checkpoints of a tuning run: manifest, part files, resume.

A run's chunks (its :class:`~linterp.tuning.plan.ChunkPlan`) are written by the parent,
each as ``part-NNNNN.parquet`` in the checkpoint directory (temporary file, then
``os.replace``, so a killed run leaves whole parts or none), next to ``manifest.json``
which records the run's identity (:meth:`RunSpec.identity`): the config hash (and the
resolved config, to name the keys that differ), seed, p, n, v-law, controller and the
chunk plan.

A resume reopens the directory, refuses a manifest that describes a different run
(naming what differs), verifies every part (row count, config hash, chunk bounds, sim
indices and the draws, which the parent redraws from the seed) and computes only the
chunks that are missing. Because every random number is drawn by the parent before
dispatch, a resumed run's table is identical, row for row and bit for bit, to an
uninterrupted one.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _arrow
from .._files import atomic_path
from ..errors import LinterpError, WriteFailed
from .backends import map_chunks
from .plan import ChunkPlan
from .progress import Tally, step_reports

__all__ = [
    "FORMAT",
    "MANIFEST",
    "Checkpoint",
    "CheckpointRequest",
    "Collect",
    "config_hash",
    "run_planned",
]

FORMAT = "linterp-tune-checkpoint/1"
MANIFEST = "manifest.json"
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
        return self.directory / f"part-{index:05d}.parquet"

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


class Collect:
    """The default sink of :func:`run_planned`: keeps every chunk's columns, in sim order."""

    def __init__(self):
        self.parts: list[dict[str, np.ndarray]] = []
        self.plan: ChunkPlan | None = None

    def start(self, plan: ChunkPlan) -> None:
        self.plan = plan

    def add(self, index: int, part: dict[str, np.ndarray]) -> None:
        self.parts.append(part)


class _InOrder:
    """Hands chunks to a sink in sim order, whatever order they finish in.

    A chunk that arrives before its turn waits here; with a checkpoint it waits on disk
    only (its part file is re-read when its turn comes), so the parent holds the columns
    of one chunk at a time, whatever n is. Verified parts of a resumed run are read the
    same way, one at a time, when their turn comes.
    """

    def __init__(self, sink, ck: Checkpoint | None):
        self.sink, self.ck = sink, ck
        self.next = 0
        self.waiting: dict[int, dict | None] = {}  # None: read it from its part file

    def add(self, index: int, part: dict | None) -> None:
        keep = part if self.ck is None or index == self.next else None
        self.waiting[index] = keep
        while self.next in self.waiting:
            part = self.waiting.pop(self.next)
            if part is None:
                part = self.ck.read_part(self.next, skip=["sim"])
            self.sink.add(self.next, part)
            self.next += 1


def _open(spec, expected, checkpoint: CheckpointRequest | None):
    """(checkpoint or None, the run's plan, the verified chunks a resume keeps)."""
    if checkpoint is None:
        return None, spec.plan, []
    ck = Checkpoint.open(
        checkpoint.directory,
        spec.identity(),
        spec.plan,
        resume=checkpoint.resume,
        chunk_size_explicit=spec.chunk_size_explicit,
    )
    # Import the writer now: a first part write that stalls on imports would let
    # finished chunks pile up unwritten, all lost to a Ctrl-C or a kill.
    import pyarrow.parquet  # noqa: F401

    done, _ = ck.scan(expected, spec.draw_columns)
    return ck, ck.plan, done  # a resume keeps the interrupted run's chunks


def run_planned(
    fn: Callable,
    spec,
    expected: Callable[[int, int], np.ndarray],
    *,
    checkpoint: CheckpointRequest | None = None,
    progress: Callable[[int], None] | None = None,
    sink=None,
    piece: int | None = None,
) -> tuple[list[dict[str, np.ndarray]], ChunkPlan]:
    """The chunk outputs of ``fn(spec, lo, hi)`` in sim order, and the plan.

    ``fn`` is the module-level chunk function (:func:`linterp.tuning.sampling.run_rows`):
    it draws its own rows and returns the draw columns first. ``expected(lo, hi)`` gives
    the draws of sims ``[lo, hi)``, against which a resumed part's roots are verified.

    The plan is the spec's, or on resume the interrupted run's. With a checkpoint every
    finished chunk is written as a part file the moment it is whole, so an interruption
    keeps every chunk received; a resume reuses the verified parts, computes the rest.

    ``sink`` (an object with ``start(plan)`` and ``add(index, part)``) receives the
    chunks instead, in sim order, each once, as soon as its turn comes; nothing is kept
    and the list returned is empty. The default, :class:`Collect`, keeps them all.

    ``progress(k)`` gets the number of simulations done so far, also while chunks compute
    (:mod:`linterp.tuning.progress`): with ``piece``, each chunk is dispatched as tasks of
    ``piece`` sims, each counted when it finishes (a chunk is joined, written as its part
    and passed on once all of its pieces are in); without, ``fn`` gets ``report=`` the
    chunk's step reporter (for the numpy engine's ``on_step``). Neither changes a bit of
    the outputs.
    """
    ck, plan, done = _open(spec, expected, checkpoint)
    out = Collect() if sink is None else sink
    try:
        out.start(plan)
        ordered = _InOrder(out, ck)
        count = sum(plan.bounds(i)[1] - plan.bounds(i)[0] for i in done)
        tally = Tally(progress, count) if progress else None
        for i in done:  # read one at a time, when its turn comes
            ordered.add(i, None)
        with step_reports(tally if piece is None else None, spec.backend) as report:
            chunks = map_chunks(
                _run_piece,
                _tasks(fn, spec, plan, set(done), piece, report),
                backend=spec.backend,
                jobs=spec.jobs,
                scheduler=spec.scheduler,
                timeout=getattr(spec, "connect_timeout", 10.0),
            )
            _collect(chunks, plan, ck, ordered, tally)
    except BaseException:
        if ck is not None:  # failed before its first part (no cluster, disk full): no trace
            ck.discard_if_empty()
        raise
    if ordered.next != plan.n_chunks:  # pragma: no cover - every chunk is dispatched once
        raise LinterpError(f"{plan.n_chunks - ordered.next} chunks never arrived")
    return (out.parts if sink is None else []), plan


def _tasks(fn, spec, plan: ChunkPlan, done: set, piece: int | None, report) -> list:
    """``(chunk index, label, args)`` of every task: the missing chunks, each whole or in
    pieces of ``piece`` sims, with the chunk's step reporter when there is one."""
    todo = []
    for i, (lo, hi) in enumerate(plan):
        if i in done:
            continue
        step = hi - lo if piece is None else piece
        for a in range(lo, hi, step):
            b = min(hi, a + step)
            rep = None if report is None else report(i, hi - lo)
            todo.append((i, f"sims {a}..{b - 1}", (fn, spec, a, b, rep)))
    return todo


def _run_piece(fn: Callable, spec, lo: int, hi: int, report) -> tuple[int, int, dict]:
    """One task: ``fn`` on sims ``[lo, hi)`` (a whole chunk or a piece of one)."""
    out = fn(spec, lo, hi) if report is None else fn(spec, lo, hi, report=report)
    return lo, hi, out


def _collect(chunks, plan, ck, ordered: _InOrder, tally: Tally | None) -> None:
    """Take each finished task as it arrives: check it, count it, and once its chunk is
    whole, join its pieces, write the chunk's part and pass the chunk on (in sim order).
    Only the pieces of chunks not yet whole wait here."""
    pending: dict[int, dict[int, dict]] = {}
    for i, (a, b, part) in chunks:
        lo, hi = plan.bounds(i)
        if len(part["cost"]) != b - a:  # never let a short chunk through
            raise LinterpError(f"chunk {i} (sims {a}..{b - 1}) returned {len(part['cost'])} rows")
        got = pending.setdefault(i, {})
        got[a] = part
        whole = sum(len(q["cost"]) for q in got.values()) == hi - lo
        if whole:
            del pending[i]
            part = got[lo] if len(got) == 1 else _joined([got[k] for k in sorted(got)])
            if ck is not None:
                ck.write_part(i, _part_table(lo, hi, part))
            ordered.add(i, part)
        if tally is not None:
            tally.count(i, b - a, chunk_done=whole)


def _joined(pieces: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([q[k] for q in pieces]) for k in pieces[0]}


def _part_table(lo, hi, part):
    return _arrow.table({"sim": np.arange(lo, hi, dtype=np.int64), **part})
