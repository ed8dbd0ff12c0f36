"""The one way a reader opens an input file: a regular file, within a size limit, or a
``DataError`` naming it.

A FIFO, socket or device named like an input would block forever or never end (``/dev/zero``
as ``poses.txt``), so only regular files are read; the check is made on the opened file
(``O_NONBLOCK`` keeps the open itself from waiting on a FIFO). Each kind of file has a size
limit that no real one comes near, checked before a byte is read, so a wrong file cannot
exhaust the memory.
"""

from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path
from typing import BinaryIO, Iterator

from mambamos.errors import DataError

_MiB = 1 << 20
# Bytes a file of each kind may hold (None: no limit; scans are bounded by the point checks).
LIMITS: dict[str, int | None] = {
    "config": 1 * _MiB,  # a BuildConfig YAML is about 6 kB
    "poses": 256 * _MiB,  # ~2 M KITTI pose rows
    "timestamps": 64 * _MiB,  # ~3 M times
    "calibration": 1 * _MiB,  # calib.txt and the KITTI(-360) calibration files: < 2 kB
    "report": 16 * _MiB,  # report.json / trajectory.json beside a map
    "checkpoint": 4096 * _MiB,  # the paper preset is ~200 MB
    "labels": 1024 * _MiB,  # 268 M labels (checked against the scan when it is known)
}


def file_kind(mode: int) -> str:
    """What a non-regular file is, for an error message (``st_mode`` of its stat)."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device"


@contextlib.contextmanager
def open_regular(
    path: str | Path, what: str, frame: int | None = None, limit: int | None = None
) -> Iterator[tuple[BinaryIO, int]]:
    """The open file and its size; DataError unless a regular file of at most ``limit`` bytes."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        raise DataError(path, f"cannot read {what} ({error.strerror})", frame) from None
    try:
        status = os.fstat(fd)
        if not stat.S_ISREG(status.st_mode):
            raise DataError(
                path,
                f"not a regular file ({file_kind(status.st_mode)}): cannot read {what} from it",
                frame,
            )
        if limit is not None and status.st_size > limit:
            raise DataError(
                path,
                f"{status.st_size:,} bytes is too large for {what} (at most "
                f"{limit:,}): the wrong file?",
                frame,
            )
        os.set_blocking(fd, True)
        handle = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with handle:
        yield handle, status.st_size


def read_bytes(
    path: str | Path, what: str, frame: int | None = None, limit: int | None = None
) -> bytes:
    """The file's bytes (at most ``limit``, default the kind's in :data:`LIMITS`)."""
    limit = LIMITS.get(what) if limit is None else limit
    with open_regular(path, what, frame, limit) as (handle, size):
        try:
            # One byte more than the limit: a file that grew after the check is refused too.
            raw = handle.read() if limit is None else handle.read(limit + 1)
        except OSError as error:
            raise DataError(path, f"cannot read {what} ({error.strerror})", frame) from error
    if limit is not None and len(raw) > limit:
        raise DataError(path, f"more than {limit:,} bytes: too large for {what}", frame)
    return raw


def read_text(
    path: str | Path, what: str, frame: int | None = None, limit: int | None = None
) -> str:
    """The file as UTF-8 text, within the kind's limit; binary content is a DataError."""
    raw = read_bytes(path, what, frame, limit)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise DataError(
            path, f"cannot read {what}: not UTF-8 text (a binary file?)", frame
        ) from None
