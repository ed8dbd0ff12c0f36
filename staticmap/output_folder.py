"""A run's output folder, all or nothing: written in a work folder, moved into place at the end.

``output_folder(out)`` checks ``out`` before any work (refuses a non-empty folder unless
``overwrite``, a file, an unwritable parent), takes a lock beside it (two runs into one folder
would interleave their files), removes what killed runs left beside it, and yields a work
folder on the same file system. Only when the block ends without an exception is the work
folder renamed to ``out`` (the previous run, with ``overwrite``, is moved aside first and then
deleted), so a crash at any moment leaves the previous complete result or nothing.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from staticmap.atomic import _umask
from staticmap.errors import DataError

logger = logging.getLogger(__name__)


# What a build writes into OUT (atomic writes used ``.<stem>.XXXX.tmp<suffix>`` beside them).
_OUTPUT_STEMS = ("raw_map", "static_map", "report", "config", "poses", "poses_tum")


def _names(out: Path) -> tuple[str, str, str]:
    """Prefixes of the work folder, the moved-aside previous run, and the lock file of ``out``."""
    return f".{out.name}.work-", f".{out.name}.old-", f".{out.name}.lock"


@contextlib.contextmanager
def output_folder(out: str | Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a work folder whose contents become ``out`` when the block succeeds."""
    out = Path(os.path.abspath(out))  # normalised: ".." or "." would make odd sibling names
    work_prefix, old_prefix, _lock = _names(out)
    created = _make_parent(out)
    try:
        with _locked(out):
            _clean_leftovers(out)
            _check_target(out, overwrite)
            work = Path(tempfile.mkdtemp(prefix=work_prefix, dir=out.parent))
            try:
                yield work
                _move_into_place(work, out, out.parent / f"{old_prefix}{os.getpid()}")
            finally:
                shutil.rmtree(work, ignore_errors=True)
    except BaseException:
        if created is not None and not out.exists():
            shutil.rmtree(created, ignore_errors=True)
        raise


def check_output(out: str | Path, overwrite: bool = False) -> Path:
    """The checks of :func:`output_folder` that change nothing: run them before long work."""
    out = Path(os.path.abspath(out))
    folder = out.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise DataError(folder, f"is a file, not a folder: {out} cannot be made (not writable)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DataError(folder, f"the folder is not writable: the run is written beside "
                        f"{out.name} and moved into place")
    _check_target(out, overwrite)
    return out


def _make_parent(out: Path) -> Path | None:
    """Create the parent of ``out``; return the outermost folder created (None if none)."""
    created = None
    folder = out.parent
    while not folder.exists():
        created, folder = folder, folder.parent
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out.parent, prefix=".write-test-"):
            pass
    except OSError as error:
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise DataError(out.parent, f"the folder is not writable ({error.strerror}): the run "
                        f"is written beside {out.name} and moved into place") from None
    return created


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """An exclusive flock on ``.<name>.lock`` (released by the kernel if the process dies)."""
    path = out.parent / _names(out)[2]
    while True:
        handle = open(path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise DataError(out, f"another run (pid {holder}) is writing this output folder; "
                            "wait for it or choose another --out") from None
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


def _clean_leftovers(out: Path) -> None:
    """Remove the work folders of killed runs; restore a previous run a crash left moved aside."""
    work_prefix, old_prefix, _lock = _names(out)
    for entry in sorted(out.parent.glob(f"{old_prefix}*")):
        if out.exists():
            logger.info("removing %s, a previous run left by a killed run", entry)
            shutil.rmtree(entry, ignore_errors=True)
        else:  # killed between moving the previous run aside and moving the new one in
            logger.warning("restoring %s from %s (a run was killed while replacing it)",
                           out, entry.name)
            os.replace(entry, out)
    for entry in sorted(out.parent.glob(f"{work_prefix}*")):
        logger.info("removing %s, the work folder of a killed run", entry)
        shutil.rmtree(entry, ignore_errors=True)
    if out.is_dir():  # temporary files of runs before the work folder existed
        old_style = [out.glob(".staticmap-work-*"), out.glob(".*_output.*.tmp.*"),
                     *(out.glob(f".{stem}.*.tmp.*") for stem in _OUTPUT_STEMS)]
        for entry in [entry for entries in old_style for entry in entries]:
            logger.info("removing %s, left by a killed run", entry)
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)


def _check_target(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise DataError(out, "the output exists and is not a folder")
    if out.is_dir() and not overwrite and any(out.iterdir()):
        raise DataError(out, "the output folder is not empty (pass --overwrite to replace "
                        "its contents, or choose another --out)")


def _move_into_place(work: Path, out: Path, old: Path) -> None:
    """Rename ``work`` to ``out``; a previous ``out`` is moved aside first, deleted after."""
    os.chmod(work, 0o777 & ~_umask())  # mkdtemp makes it 0700
    if out.exists():
        os.replace(out, old)
    os.replace(work, out)
    shutil.rmtree(old, ignore_errors=True)
