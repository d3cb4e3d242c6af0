"""Files that are whole or absent: atomic writes and up-front writability checks.

Every output of linterp goes through :func:`atomic_path`: the content is written to a
temporary file in the destination directory, which is then renamed over the target with
``os.replace``. An interrupted run never leaves a half-written file and a failed write
never clobbers an existing one. The temporary file gets the mode a plain ``open`` would
give it (0666 less the umask), not ``mkstemp``'s private 0600.

Shared by the tuning checkpoints and the result writers, so it sits below both layers and
imports nothing of linterp but its error type.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from .errors import LinterpError, WriteFailed

__all__ = [
    "atomic_path",
    "ensure_writable_dir",
    "ensure_writable_file",
    "locked_dir",
    "removed_if_left_empty",
    "staged_dir",
    "temp_prefix",
]


def _probe(path: Path, what: str) -> os.stat_result | None:
    """``os.stat`` of ``path`` or None when absent; any other failure (a name longer than
    the file system allows, a loop of links, no permission) is a one-line error."""
    try:
        return path.stat()
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise LinterpError(f"{what} '{path}': {exc.strerror}", param=what) from None


def temp_prefix(name: str) -> str:
    """``.{name}.`` with the name cut to 80 bytes (whole characters): a temporary file's
    name stays far below the 255-byte limit whatever the script of the name."""
    cut = name.encode()[:80].decode(errors="ignore")
    return f".{cut}."


def _same_device(a: str | Path, b: str | Path) -> bool:
    try:
        return os.stat(a).st_dev == os.stat(b).st_dev
    except OSError:
        return False


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(
    target: str | Path,
    *,
    what: str | None = None,
    wrap_errors: bool = True,
    tmp_dir: str | Path | None = None,
):
    """Yield a temporary path next to ``target``; on success rename it over ``target``.

    With ``wrap_errors`` an ``OSError`` (disk full, quota, a vanished directory) becomes a
    :class:`LinterpError` naming the target; without it the caller reports it itself.
    ``tmp_dir`` puts the temporary file there instead (a file written for a long time, so
    that a killed run leaves its remains in a directory of its own); it is used only when
    it lies on the target's file system, so the rename stays atomic.
    """
    target = Path(target)
    name = f"{what} '{target}'" if what else f"'{target}'"
    if target.is_symlink():  # write through the link: the link stays, its target changes
        target = Path(os.path.realpath(target))
    where = target.parent
    if tmp_dir is not None and _same_device(tmp_dir, target.parent):
        where = Path(tmp_dir)
    try:
        fd, tmp = tempfile.mkstemp(dir=where, prefix=temp_prefix(target.name), suffix=".tmp")
    except OSError as exc:
        if not wrap_errors:
            raise
        raise WriteFailed(f"cannot write {name}: {exc.strerror}") from None
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and wrap_errors:
            raise WriteFailed(f"cannot write {name}: {exc.strerror or exc}") from None
        raise


def ensure_writable_dir(path: str | Path, what: str = "out") -> Path:
    """Create the directory if needed and prove it is writable, before any work."""
    d = Path(path)
    st = _probe(d, what)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise LinterpError(f"{what} '{d}' exists and is not a directory", param=what)
    try:
        d.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=d, prefix=".linterp-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise LinterpError(
            f"{what} '{d}' is not a writable directory: {exc.strerror}", param=what
        ) from None
    return d


def ensure_writable_file(path: str | Path, what: str = "out") -> Path:
    """Check that ``path`` can be (re)written without creating or touching it."""
    f = Path(path)
    st = _probe(f, what)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise LinterpError(f"{what} '{f}' is a directory; give a file name", param=what)
    parent = f.parent if str(f.parent) else Path(".")
    if not parent.is_dir():
        raise LinterpError(f"{what} '{f}': directory '{parent}' does not exist", param=what)
    if not os.access(parent, os.W_OK | os.X_OK) or (f.exists() and not os.access(f, os.W_OK)):
        raise LinterpError(f"{what} '{f}' is not writable", param=what)
    # os.access trusts the permission bits (always "yes" for root) and knows nothing of
    # read-only mounts or /proc: prove it with the very temporary file a write would make
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=temp_prefix(f.name), suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise LinterpError(f"{what} '{f}' is not writable: {exc.strerror}", param=what) from None
    return f


@contextlib.contextmanager
def locked_dir(path: str | Path, what: str = "out", holder: str = "another linterp run"):
    """Hold an exclusive ``flock`` on directory ``path`` for the block, or refuse at once.

    The lock is on the directory itself, so no lock file is created or left behind, and
    the kernel releases it when the holder exits or is killed: a stale lock cannot exist.
    """
    import fcntl

    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise LinterpError(
                f"{what} '{path}' is in use by {holder}; wait for it to finish or choose "
                f"another {what}",
                param=what,
            ) from None
        yield Path(path)
    finally:
        os.close(fd)


@contextlib.contextmanager
def removed_if_left_empty(out: str | Path, what: str = "out"):
    """For a command that creates ``out`` and then fails (a full disk, Ctrl-C, a failed
    chunk): remove ``out`` again when this block created it and left it empty, so a
    failed run leaves no empty directory behind. A directory that existed is kept."""
    out = Path(out)
    created = _probe(out, what) is None
    try:
        yield out
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only an empty one: a kept checkpoint stays
        raise


@contextlib.contextmanager
def staged_dir(out: str | Path, what: str = "out"):
    """One transaction for the several files of one command: yield a hidden staging
    directory inside ``out``; on success every file in it is renamed into ``out`` (its
    subdirectories kept), on any failure the staging directory is removed, and so is
    ``out`` when this call created it and it is still empty. A full disk therefore
    leaves either all the files or none of them."""
    import shutil

    out = Path(out)
    created = _probe(out, what) is None
    ensure_writable_dir(out, what)
    try:
        stage = Path(tempfile.mkdtemp(prefix=".linterp-stage-", dir=out))
    except OSError as exc:
        raise WriteFailed(f"cannot write {what} '{out}': {exc.strerror}") from None
    try:
        yield stage
        _commit(stage, out)
    except BaseException as exc:
        if created:
            with contextlib.suppress(OSError):
                shutil.rmtree(stage)
                out.rmdir()  # only if nothing else appeared in it meanwhile
        if isinstance(exc, OSError):
            raise WriteFailed(f"cannot write {what} '{out}': {exc.strerror or exc}") from None
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _commit(stage: Path, out: Path) -> None:
    """Rename every file of ``stage`` to the same place under ``out`` (no data copied)."""
    os.chmod(stage, 0o777 & ~_umask())
    for src in sorted(stage.rglob("*")):
        dst = out / src.relative_to(stage)
        if src.is_dir():
            dst.mkdir(exist_ok=True)
        else:
            os.replace(src, dst)
