"""Writes that never leave a truncated file: write to a temporary name, then rename."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import IO, Iterator


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    For writers that take a file name (open3d, numpy). The suffix is kept so that
    extension-sniffing writers pick the right format.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file 0600; give it the mode a plain open() would (umask applied).
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path`` and rename it onto ``path`` when the block ends."""
    with atomic_path(path) as tmp:
        with open(tmp, mode) as handle:
            yield handle


def write_text(path: str | Path, text: str) -> None:
    with atomic_open(path, "w") as handle:
        handle.write(text)


def write_json(path: str | Path, data: dict) -> None:
    """``data`` as indented JSON (report.json, trajectory.json), atomically."""
    write_text(path, json.dumps(data, indent=2) + "\n")


@contextlib.contextmanager
def removed_on_failure(path: str | Path) -> Iterator[Path]:
    """Undo what the block added under the folder ``path`` if it raises.

    A failed build or predict must not leave empty or half-filled output folders: on an
    exception the folder is removed if the block created it (with the parents it created),
    else only the entries the block added are removed (what was there before is kept). The
    exception propagates.
    """
    path = Path(path)
    existed = path.exists()
    before = set(path.iterdir()) if existed and path.is_dir() else set()
    created = path  # the outermost folder of ``path`` that does not exist yet
    while not existed and not created.parent.exists():
        created = created.parent
    try:
        yield path
    except BaseException:
        if not existed:
            shutil.rmtree(created, ignore_errors=True)
        elif path.is_dir():
            for entry in set(path.iterdir()) - before:
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry, ignore_errors=True)
                else:
                    entry.unlink(missing_ok=True)
        raise
