"""The drives of a batch: their names, their output folders, and which are already built."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from staticmap.errors import DataError
from staticmap.output_folder import check_output
from staticmap.output_policy import read_marker
from staticmap.pipeline.files import FILES

# Passed on to every task (a remote node has its own environment): kernels, test hooks.
ENV_PREFIX = "STATICMAP_"


@dataclass
class DriveJob:
    """One drive's build, everything a task needs (plain values: it crosses processes)."""

    name: str
    path: str
    out: str
    settings: dict
    frames: str | None = None
    overwrite: bool = False
    sequence: str | None = None
    topic: str | None = None
    env: dict[str, str] = field(default_factory=dict)


def drive_name(path: Path) -> str:
    """A drive's folder name under the batch's ``out``: the folder's name, a file's stem."""
    whole = path.resolve() if path.name in ("", ".", "..") else path
    return whole.stem if whole.is_file() else whole.name


def name_drives(drives: list[Path]) -> list[str]:
    """One name per drive; two drives of one name would write into one folder: refused."""
    names = [drive_name(Path(drive)) for drive in drives]
    seen: dict[str, Path] = {}
    for name, drive in zip(names, drives):
        if name in seen:
            raise DataError(
                drive,
                f"two drives are named {name!r} ({seen[name]} and {drive}): each drive's "
                "output is OUT/<name>, so give them distinct folder names",
            )
        seen[name] = drive
    return names


def is_complete(folder: Path) -> bool:
    """Whether ``folder`` holds a complete ``build`` (its marker and its report)."""
    marker = read_marker(folder)
    return (
        bool(marker) and marker.get("command") == "build" and (folder / FILES["report"]).is_file()
    )


def preflight(out: Path, overwrite: bool, inputs: list[Path | None]) -> str | None:
    """The output checks of ``staticmap build``, before any work: None, or why not."""
    try:
        check_output(out, overwrite, inputs=inputs)
    except DataError as error:
        return str(error)
    return None


def passed_env() -> dict[str, str]:
    return {key: value for key, value in os.environ.items() if key.startswith(ENV_PREFIX)}
