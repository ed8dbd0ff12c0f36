"""Nothing of the user's is ever deleted, and no file can hang or exhaust the tool (issue 25).

Every case of ``tests/hostile_cases.py`` runs the real command line in a fresh process: it
must exit with status 2 and one line naming the file and the problem, no traceback, before any
work (no progress bar has started), with every input file unchanged (checksums). The times and
the peak memory are measured by benchmarks/hostile_inputs.py; here they are only bounded
loosely, to catch a hang or a runaway read.
"""

from __future__ import annotations

import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hostile_cases import CASES, Probe, Workspace, checksums, run_probe

from staticmap.datasets import write_semantic_kitti
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig


@pytest.fixture(scope="module")
def space(tmp_path_factory) -> Workspace:
    config = SimulationConfig(frames=4, seed=6, sensor=SensorConfig(beams=16, columns=256))
    root = tmp_path_factory.mktemp("safety")
    sequence = write_semantic_kitti(
        root / "original" / "seq",
        simulate(config),
        progress=False,
        extra_text={"simulation.yaml": "frames: 4\nseed: 6\n"},
    )
    return Workspace(root, sequence)


def assert_refused(probe: Probe, timeout: float = 60) -> None:
    check_refused(probe, run_probe(probe, timeout=timeout))


def check_refused(probe: Probe, outcome) -> None:
    lines = outcome.stderr.strip().splitlines()
    assert outcome.returncode == 2, outcome.stderr[-3000:]
    assert len(lines) == 1 and lines[0].startswith("error: "), outcome.stderr[-3000:]
    assert probe.expect in lines[0], lines[0]
    assert "Traceback" not in outcome.stderr
    assert "odometry" not in outcome.stderr  # refused before the first stage started
    assert outcome.changed == [], f"input changed: {outcome.changed}"
    assert outcome.peak_mb < 400, f"{outcome.peak_mb:.0f} MB"


@pytest.mark.slow
def test_each_hostile_case_is_one_early_line_and_the_input_is_untouched(space):
    # Four at a time: each case is a fresh process that mostly waits on its imports.
    probes = {name: make(space) for name, make in CASES.items()}
    with ThreadPoolExecutor(max_workers=4) as pool:
        outcomes = dict(zip(probes, pool.map(lambda probe: run_probe(probe, 120), probes.values())))
    failures = []
    for name, probe in probes.items():
        try:
            check_refused(probe, outcomes[name])
        except AssertionError as error:
            failures.append(f"{name}: {error}")
    assert not failures, "\n".join(failures)


def test_through_a_bind_mount_the_input_is_still_recognised(space, tmp_path):
    seq = space.copy("bind_mount")
    view = tmp_path / "view"
    view.mkdir()
    if (
        subprocess.run(
            ["mount", "--bind", str(seq.parent), str(view)], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("bind mounts need root and mount rights here")
    try:
        # The same folder under another path: resolve() cannot tell, device and inode can.
        assert_refused(
            Probe(
                [
                    "build",
                    str(seq),
                    "--out",
                    str(view / "seq" / "velodyne"),
                    "--overwrite",
                    "--labeler",
                    "none",
                ],
                [seq],
                "inside the input",
            )
        )
        assert_refused(
            Probe(
                ["poses", str(view / "seq"), "--out", str(seq), "--overwrite"],
                [seq],
                "is the input",
            )
        )
    finally:
        subprocess.run(["umount", str(view)], check=True)


def _mount_tmpfs(folder: Path, size: str = "64m") -> None:
    folder.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
            capture_output=True,
        ).returncode
        != 0
    ):
        pytest.skip("mounting a tmpfs needs root and mount rights here")


@pytest.mark.slow
def test_a_mount_point_as_out_gets_the_run_inside_it(space, tmp_path):
    seq = space.copy("mount_point")
    out = tmp_path / "disk"
    _mount_tmpfs(out)
    try:
        before = checksums([seq])
        first = run_probe(
            Probe(["build", str(seq), "--out", str(out), "--labeler", "none"], [seq], ""),
            timeout=300,
        )
        assert first.returncode == 0, first.stderr[-3000:]
        names = sorted(p.name for p in out.iterdir())
        assert "static_map.ply" in names and ".staticmap-run.json" in names
        assert not [n for n in names if n.startswith((".staticmap-work", ".staticmap-old"))]
        (out / "static_map.ply").write_bytes(b"stale")  # replaced by the rerun, not merged
        again = run_probe(
            Probe(
                ["build", str(seq), "--out", str(out), "--labeler", "none", "--overwrite"],
                [seq],
                "",
            ),
            timeout=300,
        )
        assert again.returncode == 0, again.stderr[-3000:]
        assert (out / "static_map.ply").read_bytes() != b"stale"
        assert sorted(p.name for p in out.iterdir()) == names
        assert checksums([seq]) == before
    finally:
        subprocess.run(["umount", str(out)], check=True)


def test_a_full_disk_is_one_line_and_leaves_no_half_output(space, tmp_path):
    seq = space.copy("full_disk")
    disk = tmp_path / "small"
    _mount_tmpfs(disk, size="64k")
    try:
        outcome = run_probe(
            Probe(["predict", str(seq), "--out", str(disk / "out")], [seq], "", tool="mambamos"),
            timeout=300,
        )
        assert outcome.returncode == 2, outcome.stderr[-3000:]
        assert "Traceback" not in outcome.stderr
        assert "No space left on device" in outcome.stderr.strip().splitlines()[-1]
        assert list(disk.iterdir()) == []  # no half-written output, no work folder
        assert outcome.changed == []
    finally:
        subprocess.run(["umount", str(disk)], check=True)


def test_poses_during_a_build_is_refused_before_its_odometry(space, tmp_path):
    from staticmap.output_folder import output_folder

    seq = space.copy("poses_during_build")
    out = tmp_path / "map"
    with output_folder(out, command="build") as work:  # what a running build holds
        (work / "static_map.ply").write_text("the build's")
        probe = Probe(["poses", str(seq), "--out", str(out), "--overwrite"], [seq], "another run")
        assert_refused(probe)
    assert (out / "static_map.ply").read_text() == "the build's"


def test_an_interrupted_swap_into_a_mount_point_is_undone_or_finished(tmp_path, monkeypatch):
    import json

    from staticmap import output_mount
    from staticmap.output_folder import output_folder
    from staticmap.output_policy import MARKER

    out = tmp_path / "disk"
    out.mkdir()
    monkeypatch.setattr(output_mount.os.path, "ismount", lambda path: str(path) == str(out))
    with output_folder(out) as work:
        (work / "a.txt").write_text("old run")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt"]
    # Killed while moving the new entries in: the old run comes back, the new half goes.
    old = out / ".staticmap-old-1"
    old.mkdir()
    for name in (MARKER, "a.txt"):
        (out / name).rename(old / name)
    (old / ".incoming.json").write_text(json.dumps(["b.txt"]))
    (out / "b.txt").write_text("half of the new run")
    with pytest.raises(Exception, match="not empty"):
        with output_folder(out):
            pass
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a.txt"]
    assert (out / "a.txt").read_text() == "old run"
    # Killed after the new marker arrived: the new run stays, the old one is deleted.
    old.mkdir()
    (old / "a.txt").write_text("older run")
    with output_folder(out, overwrite=True) as work:
        (work / "c.txt").write_text("new run")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "c.txt"]


def test_a_read_only_disk_is_one_line_before_any_work(space, tmp_path):
    seq = space.copy("read_only")
    disk = tmp_path / "ro"
    disk.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(disk)], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("mounting a tmpfs needs root and mount rights here")
    try:
        for tool, command in (("mambamos", "predict"), ("staticmap", "build")):
            assert_refused(
                Probe(
                    [command, str(seq), "--out", str(disk / "out")],
                    [seq],
                    "not writable",
                    tool=tool,
                )
            )
    finally:
        subprocess.run(["umount", str(disk)], check=True)
