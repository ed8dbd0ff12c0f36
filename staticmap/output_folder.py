"""A run's output folder, all or nothing: written in a work folder, moved into place at the end.

``output_folder(out, inputs=...)`` checks ``out`` before any work (the policy of
:mod:`staticmap.output_policy`: never an input, ``--overwrite`` only over an earlier run), takes
a lock (two runs into one folder would interleave their files), removes what killed runs left,
and yields a work folder on the same file system. Only when the block ends without an
exception is the work folder renamed to ``out`` (the previous run, with ``overwrite``, is moved
aside first and then deleted), so a crash at any moment leaves the previous complete result or
nothing. A mount point cannot be renamed: there the work folder and the lock live inside it and
the finished files are moved in one by one (:mod:`staticmap.output_mount`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import logging
import os
import shutil
import tempfile
import uuid
from pathlib import Path
from typing import Iterable, Iterator

from mambamos.files.atomic import _umask
from staticmap.errors import DataError
from staticmap.output_mount import Layout, layout_of, swap_contents
from staticmap.output_policy import check_not_input, check_replaceable, write_marker

logger = logging.getLogger(__name__)

# Failures of the disk, not of the run: a full disk, a quota, a read-only or vanished mount.
_WRITE_ERRORS = {
    errno.ENOSPC,
    errno.EDQUOT,
    errno.EROFS,
    errno.EACCES,
    errno.EPERM,
    errno.EIO,
    errno.EFBIG,
}

# What a build writes into OUT (atomic writes used ``.<stem>.XXXX.tmp<suffix>`` beside them).
_OUTPUT_STEMS = ("raw_map", "static_map", "report", "config", "poses", "poses_tum")


@contextlib.contextmanager
def output_folder(
    out: str | Path,
    overwrite: bool = False,
    inputs: Iterable[str | Path | None] = (),
    command: str = "run",
    run_id: str | None = None,
) -> Iterator[Path]:
    """Yield a work folder whose contents become ``out`` when the block succeeds.

    ``inputs`` are the paths the run reads (sequence, config, weights): ``out`` may not be,
    hold or lie inside any of them. The folder gets the marker of a complete run
    (``command``, ``run_id``) just before it is moved into place."""
    out = Path(os.path.abspath(out))  # normalised: ".." or "." would make odd sibling names
    check_not_input(out, inputs)
    created = _make_parent(out)
    try:
        layout = layout_of(out)
        with _locked(out, layout.lock):
            _clean_leftovers(out, layout)
            check_replaceable(out, overwrite)
            work = Path(tempfile.mkdtemp(prefix=layout.work_prefix, dir=layout.work_dir))
            try:
                yield work
                write_marker(work, command, run_id or uuid.uuid4().hex)
                _move_into_place(work, out, layout)
            except OSError as error:
                reason = _disk_problem(error, layout.work_dir)
                if reason is None:
                    raise
                where = f" writing {Path(error.filename).name}" if error.filename else ""
                raise DataError(
                    out,
                    f"cannot write the output ({reason}{where}); the "
                    "previous contents are unchanged",
                ) from error
            finally:
                shutil.rmtree(work, ignore_errors=True)
    except BaseException:
        if created is not None and not out.exists():
            shutil.rmtree(created, ignore_errors=True)
        raise


def check_output(
    out: str | Path, overwrite: bool = False, inputs: Iterable[str | Path | None] = ()
) -> Path:
    """The checks of :func:`output_folder` that change nothing: run them before long work."""
    out = Path(os.path.abspath(out))
    check_not_input(out, inputs)
    folder = out.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise DataError(folder, f"is a file, not a folder: {out} cannot be made (not writable)")
    writable = out if out.is_dir() and os.path.ismount(out) else folder
    if not os.access(writable, os.W_OK | os.X_OK):
        raise DataError(
            writable,
            f"the folder is not writable: the run is written beside "
            f"{out.name} and moved into place",
        )
    check_replaceable(out, overwrite)
    return out


def _disk_problem(error: OSError, folder: Path) -> str | None:
    """Why the disk refused a write (None when ``error`` is not the disk's): its errno, or a
    full disk behind a short write (numpy's ``tofile`` raises without an errno)."""
    if error.errno in _WRITE_ERRORS:
        return error.strerror
    if error.errno is None:
        try:
            status = os.statvfs(folder)
        except OSError:
            return None
        if status.f_bavail * status.f_frsize < (1 << 20):
            return os.strerror(errno.ENOSPC)
    return None


def _make_parent(out: Path) -> Path | None:
    """Create the parent of ``out``; return the outermost folder created (None if none)."""
    created = None
    folder = out.parent
    while not folder.exists():
        created, folder = folder, folder.parent
    probe = out if out.is_dir() and os.path.ismount(out) else out.parent
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=probe, prefix=".write-test-"):
            pass
    except OSError as error:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise DataError(
            probe,
            f"the folder is not writable ({error.strerror}): the run "
            f"is written beside {out.name} and moved into place",
        ) from None
    return created


@contextlib.contextmanager
def _locked(out: Path, path: Path) -> Iterator[None]:
    """An exclusive flock on ``path`` (released by the kernel if the process dies)."""
    while True:
        handle = open(path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read(64).strip() or "?"
            handle.close()
            raise DataError(
                out,
                f"another run (pid {holder}) is writing this output folder; "
                "wait for it or choose another --out",
            ) from None
        # The holder before us may have unlinked the file after we opened it: lock the new one.
        if path.exists() and os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino:
            break
        handle.close()
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        path.unlink(missing_ok=True)
        handle.close()


def _clean_leftovers(out: Path, layout: Layout) -> None:
    """Remove the work folders of killed runs; restore a previous run a crash left moved aside."""
    if layout.inside:
        from staticmap.output_mount import recover_swap

        recover_swap(out)
    for entry in sorted(out.parent.glob(f"{layout.old_prefix}*")) if not layout.inside else []:
        if out.exists():
            logger.info("removing %s, a previous run left by a killed run", entry)
            shutil.rmtree(entry, ignore_errors=True)
        else:  # killed between moving the previous run aside and moving the new one in
            logger.warning(
                "restoring %s from %s (a run was killed while replacing it)", out, entry.name
            )
            os.replace(entry, out)
    for entry in sorted(layout.work_dir.glob(f"{layout.work_prefix}*")):
        logger.info("removing %s, the work folder of a killed run", entry)
        shutil.rmtree(entry, ignore_errors=True)
    if out.is_dir():  # temporary files of runs before the work folder existed
        old_style = [
            out.glob(".staticmap-work-*"),
            out.glob(".*_output.*.tmp.*"),
            *(out.glob(f".{stem}.*.tmp.*") for stem in _OUTPUT_STEMS),
        ]
        for entry in [entry for entries in old_style for entry in entries]:
            logger.info("removing %s, left by a killed run", entry)
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)


def _move_into_place(work: Path, out: Path, layout: Layout) -> None:
    """Rename ``work`` to ``out``; a previous ``out`` is moved aside first, deleted after."""
    os.chmod(work, 0o777 & ~_umask())  # mkdtemp makes it 0700
    if layout.inside:
        swap_contents(work, out)
        return
    old = out.parent / f"{layout.old_prefix}{os.getpid()}"
    if out.exists():
        os.replace(out, old)
    os.replace(work, out)
    shutil.rmtree(old, ignore_errors=True)
