"""The output folder is all or nothing: refused when not empty, locked, replaced only at the end."""

import fcntl
import os

import pytest

from staticmap.errors import DataError
from staticmap.output_folder import output_folder
from staticmap.output_policy import MARKER


def names(folder) -> list[str]:
    """The entries of a run's folder without its marker."""
    return sorted(p.name for p in folder.iterdir() if p.name != MARKER)


def test_a_non_empty_folder_is_refused_unless_overwrite_which_replaces_it_whole(tmp_path):
    out = tmp_path / "map"
    with output_folder(out) as work:
        for k in range(5):
            (work / f"{k}.label").write_text("old")
    with pytest.raises(DataError, match="not empty.*--overwrite"):
        with output_folder(out):
            raise AssertionError("entered a non-empty folder")
    with output_folder(out, overwrite=True) as work:
        (work / "0.label").write_text("new")
        assert names(out) == [f"{k}.label" for k in range(5)]
    # No stale files of the earlier run, and nothing beside it (no work folder, no lock).
    assert names(out) == ["0.label"]
    assert (out / "0.label").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["map"]


def test_a_failed_run_leaves_the_previous_result_and_no_created_parents(tmp_path):
    out = tmp_path / "map"
    with output_folder(out) as work:
        (work / "a").write_text("previous")
    with pytest.raises(KeyboardInterrupt):
        with output_folder(out, overwrite=True) as work:
            (work / "b").write_text("half")
            raise KeyboardInterrupt
    assert names(out) == ["a"] and len(list(tmp_path.iterdir())) == 1
    with pytest.raises(RuntimeError):
        with output_folder(tmp_path / "deep" / "er" / "map"):
            raise RuntimeError
    assert not (tmp_path / "deep").exists()


def test_a_second_run_into_a_locked_folder_stops_naming_the_holder(tmp_path):
    out = tmp_path / "map"
    lock = tmp_path / ".map.lock"
    with open(lock, "w") as handle:  # what a running build holds
        fcntl.flock(handle, fcntl.LOCK_EX)
        handle.write("4242\n")
        handle.flush()
        with pytest.raises(DataError, match=r"another run \(pid 4242\)"):
            with output_folder(out):
                raise AssertionError("entered a locked folder")
    with output_folder(out) as work:  # free again
        assert (tmp_path / ".map.lock").read_text().strip() == str(os.getpid())
        (work / "a").write_text("x")
    assert not lock.exists()


def test_leftovers_of_killed_runs_are_removed_or_restored(tmp_path):
    out = tmp_path / "map"
    killed_work = tmp_path / ".map.work-abc"
    killed_work.mkdir()
    (killed_work / "scan_000001.npz").write_bytes(b"x" * 100)
    with output_folder(out) as work:
        (work / "a").write_text("x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map"]
    # Killed between moving the previous run aside and moving the new one in: restore it.
    os.replace(out, tmp_path / ".map.old-77")
    old_style = [
        tmp_path / ".map.old-77" / ".staticmap-work-x1",
        tmp_path / ".map.old-77" / ".static_map.q.tmp.ply",
    ]
    old_style[0].mkdir()
    old_style[1].write_bytes(b"")
    (tmp_path / ".map.old-77" / ".mine.tmp.txt").write_text("not ours")
    with pytest.raises(DataError, match="not empty"):
        with output_folder(out):
            pass
    # Restored, the old-style temporaries removed, a user's file that looks alike kept.
    assert names(out) == [".mine.tmp.txt", "a"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map"]


def test_an_output_that_is_a_file_or_under_a_file_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    with pytest.raises(DataError, match="not a folder"):
        with output_folder(blocker, overwrite=True):
            pass
    with pytest.raises(DataError, match="not writable"):
        with output_folder(blocker / "map"):
            pass
    assert blocker.read_text() == "mine"
