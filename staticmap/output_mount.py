"""Where a run's work folder and lock live, and the file-by-file swap into a mount point.

A folder is replaced by renaming a finished work folder beside it onto it. A mount point cannot
be renamed (EBUSY), and a work folder beside it would be written to the parent's disk, so there
the work folder and the lock live inside it, and the finished entries are moved in one by one:
the old entries aside first, a journal of the incoming names, then the new ones, the run's
marker last. :func:`recover_swap` finishes or undoes a swap that a kill interrupted.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from staticmap.output_policy import MARKER, visible_entries

logger = logging.getLogger(__name__)

_JOURNAL = ".incoming.json"


@dataclass(frozen=True)
class Layout:
    """The work folder's parent and prefix, the moved-aside prefix and the lock of an output."""

    inside: bool
    work_dir: Path
    work_prefix: str
    old_prefix: str
    lock: Path


def layout_of(out: Path) -> Layout:
    if out.is_dir() and os.path.ismount(out):
        return Layout(True, out, ".staticmap-work-", ".staticmap-old-", out / ".staticmap.lock")
    return Layout(
        False,
        out.parent,
        f".{out.name}.work-",
        f".{out.name}.old-",
        out.parent / f".{out.name}.lock",
    )


def swap_contents(work: Path, out: Path) -> None:
    """Make the entries of ``work`` the contents of ``out`` (a mount point), entry by entry."""
    old = out / f".staticmap-old-{os.getpid()}"
    old.mkdir()
    for entry in [out / MARKER, *visible_entries(out)]:  # the marker first: incomplete now
        if entry.exists() or entry.is_symlink():
            os.replace(entry, old / entry.name)
    incoming = sorted(entry.name for entry in work.iterdir() if entry.name != MARKER)
    journal = old / f"{_JOURNAL}.tmp"
    journal.write_text(json.dumps(incoming), encoding="utf-8")
    os.replace(journal, old / _JOURNAL)
    for name in incoming:
        os.replace(work / name, out / name)
    os.replace(work / MARKER, out / MARKER)  # last: from now on the folder is complete
    shutil.rmtree(old, ignore_errors=True)


def recover_swap(out: Path) -> None:
    """Finish (delete the moved-aside run) or undo (restore it) a swap a kill interrupted."""
    for old in sorted(out.glob(".staticmap-old-*")):
        journal = old / _JOURNAL
        if (out / MARKER).exists():  # the new run's (swap done) or the old one's (not begun)
            logger.info("removing %s, a previous run left by a killed run", old)
            shutil.rmtree(old, ignore_errors=True)
            continue
        logger.warning("restoring %s from %s (a run was killed while replacing it)", out, old.name)
        if journal.exists():
            for name in json.loads(journal.read_text(encoding="utf-8")):
                entry = out / name
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry, ignore_errors=True)
                elif entry.exists() or entry.is_symlink():
                    entry.unlink()
            journal.unlink()
        for entry in old.iterdir():
            os.replace(entry, out / entry.name)
        old.rmdir()
