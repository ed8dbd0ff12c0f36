"""What a command may write over: never its input, and only a folder of its own earlier run.

One policy for every command that writes a folder (``build``, ``poses``, ``simulate``, ``demo``,
``mambamos predict``, ``mambamos train``): the output may not be an input, contain one, or lie
inside one, compared by device and inode so that a symlink or a bind mount of the input is
caught too; ``--overwrite`` replaces only an empty folder or one that holds the marker a
complete run leaves (:data:`MARKER`), and otherwise names what is there and refuses.
"""

from __future__ import annotations

import json
import os
import time
from importlib import metadata
from pathlib import Path
from typing import Iterable

from staticmap.errors import DataError

# Written last into every complete output folder; --overwrite replaces only folders with it.
MARKER = ".staticmap-run.json"


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        status = os.stat(path)
    except OSError:
        return None
    return status.st_dev, status.st_ino


def _chain(path: Path) -> list[tuple[int, int]]:
    """Device and inode of ``path`` (when it exists) and of every existing folder above it."""
    identities = []
    for folder in (path, *path.parents):
        identity = _identity(folder)
        if identity is not None:
            identities.append(identity)
    return identities


def check_not_input(out: str | Path, inputs: Iterable[str | Path | None]) -> None:
    """DataError when ``out`` is an input, holds one, or lies inside one (by device and inode)."""
    out = Path(os.path.abspath(out))
    out_chain = _chain(out)
    out_identity = _identity(out)
    for given in inputs:
        if given is None:
            continue
        path = Path(os.path.abspath(given))
        identity = _identity(path)
        if identity is None:  # not a file (an in-memory sequence's name): nothing to protect
            continue
        if identity == out_identity:
            raise DataError(out, f"the output is the input {given}: choose another --out")
        if identity in out_chain:
            raise DataError(
                out,
                f"the output lies inside the input {given}: writing there "
                "would change the input; choose an --out outside it",
            )
        if out_identity is not None and out_identity in _chain(path):
            raise DataError(
                out,
                f"the output folder holds the input {given}: --overwrite "
                "would delete it; choose another --out",
            )


def visible_entries(folder: Path) -> list[Path]:
    """The entries of ``folder`` that are not this tool's own hidden bookkeeping."""
    return sorted(entry for entry in folder.iterdir() if not _is_bookkeeping(entry.name))


def _is_bookkeeping(name: str) -> bool:
    return name == MARKER or name.startswith(
        (".staticmap-work-", ".staticmap-old-", ".staticmap.lock")
    )


def check_replaceable(out: Path, overwrite: bool) -> None:
    """DataError unless ``out`` is absent, empty, or (with ``overwrite``) an earlier run's."""
    if out.exists() and not out.is_dir():
        raise DataError(out, "the output exists and is not a folder")
    if not out.is_dir():
        return
    try:
        entries = visible_entries(out)
    except OSError as error:
        raise DataError(out, f"cannot list the output folder ({error.strerror})") from None
    if not entries:
        return
    if not overwrite:
        raise DataError(
            out,
            "the output folder is not empty (pass --overwrite to replace "
            "an earlier run, or choose another --out)",
        )
    if not (out / MARKER).is_file():
        raise DataError(
            out,
            f"--overwrite replaces only the folder of an earlier staticmap run, "
            f"and this one holds other files (e.g. {entries[0].name!r}, "
            f"{len(entries)} entries in all): choose another --out",
        )


def write_marker(folder: Path, command: str, run_id: str) -> None:
    """The marker of a complete run (the last file written into the work folder)."""
    try:
        version = metadata.version("staticmap")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        version = "unknown"
    record = {
        "tool": "staticmap",
        "version": version,
        "command": command,
        "run_id": run_id,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    (folder / MARKER).write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")


def read_marker(folder: str | Path) -> dict | None:
    """The marker of the run in ``folder``, or None when it has none (or an unreadable one)."""
    try:
        return json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def check_run_folder(
    out: str | Path, inputs: Iterable[str | Path | None], own_files: Iterable[str]
) -> None:
    """For a folder a command resumes into (``mambamos train``'s run folder): not an input, and
    either empty, absent, or holding one of the command's ``own_files`` (else not its folder)."""
    check_not_input(out, inputs)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DataError(out, "the output exists and is not a folder")
    if not out.is_dir():
        return
    entries = visible_entries(out)
    if entries and not any((out / name).is_file() for name in own_files):
        raise DataError(
            out,
            f"the folder holds other files (e.g. {entries[0].name!r}), not a "
            f"run of this command (none of {', '.join(own_files)}): choose another "
            "--out",
        )
