"""``staticmap build-many`` (issue 32): one build per drive on a local Ray instance, the same
outputs as ``staticmap build``; a bad drive is reported while the others finish; a worker that
dies is retried and leaves no half-written folder; a rerun skips what is built."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from check_identical import file_hash  # benchmarks/: PLY comment lines left out
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.datasets import write_semantic_kitti
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.many.batch import build_many
from staticmap.pipeline.stages import CRASH_ENV
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

FRAMES = 4  # each drive's; the three are one simulated drive of 12 scans, cut in three
# Quick builds: ground-truth labels and poses, and a small sensor.
OPTIONS = ["--labeler", "oracle", "--poses", "ground-truth"]


def settings() -> BuildConfig:
    return BuildConfig.model_validate(
        {"labeler": {"name": "oracle"}, "poses": {"source": "ground-truth"}}
    )


@pytest.fixture(scope="module")
def drives(tmp_path_factory) -> list[Path]:
    """Three drives of 4 scans (one simulation: the world is most of its cost)."""
    root = tmp_path_factory.mktemp("drives")
    config = SimulationConfig(
        frames=3 * FRAMES, seed=1, standstill=0.0, sensor=SensorConfig(beams=16, columns=256)
    )
    scans = list(simulate(config))
    made = []
    for part in range(3):
        path = root / f"drive{part + 1}"
        write_semantic_kitti(path, scans[part * FRAMES : (part + 1) * FRAMES], progress=False)
        made.append(path)
    return made


@pytest.fixture(scope="module")
def corrupt(drives, tmp_path_factory) -> Path:
    """drive1 with its fourth scan cut short (not a whole number of points)."""
    path = tmp_path_factory.mktemp("corrupt") / "broken"
    shutil.copytree(drives[0], path)
    scan = sorted((path / "velodyne").glob("*.bin"))[3]
    scan.write_bytes(scan.read_bytes()[:1000])
    return path


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module (2 CPUs, no dashboard), shut down after it."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def hashes(out: Path) -> dict[str, str]:
    kept = ["raw_map.ply", "static_map.ply", "poses.txt", "poses_tum.txt"]
    kept += [str(p.relative_to(out)) for p in sorted((out / "labels").glob("*.label"))]
    return {name: file_hash(out / name) for name in kept}


def no_leftovers(folder: Path) -> list[str]:
    """Work folders or temporary files a killed build left (none may remain)."""
    return sorted(p.name for p in folder.rglob("*") if ".work-" in p.name or ".tmp" in p.name)


@pytest.mark.slow  # about 30 s (Ray's start, three builds): the default run stays under 10 min
def test_build_many_on_ray_matches_three_builds_reports_a_corrupt_drive_and_skips_on_rerun(
    drives, corrupt, local_ray, tmp_path
):
    runner = CliRunner()
    for drive in drives:
        one = tmp_path / "one" / drive.name
        done = runner.invoke(app, ["build", str(drive), "--out", str(one), *OPTIONS])
        assert done.exit_code == 0, done.output
    many = tmp_path / "many"
    done = runner.invoke(
        app,
        ["build-many", *map(str, [*drives, corrupt]), "--out", str(many), "--cpus-per-drive", "1"]
        + OPTIONS,
    )
    assert done.exit_code == 1, done.output  # a drive failed: the batch says so
    assert "4 drives on ray" in done.output and "summary.json" in done.output
    summary = json.loads((many / "summary.json").read_text())
    assert summary["backend"] == "ray" and (summary["built"], summary["failed"]) == (3, 1)
    *rows, broken = summary["rows"]
    for drive, row in zip(drives, rows):
        assert hashes(many / drive.name) == hashes(tmp_path / "one" / drive.name)
        report = json.loads((tmp_path / "one" / drive.name / "report.json").read_text())
        assert row["status"] == "built" and row["scans"] == FRAMES and row["node_id"]
        assert (row["ghosts_before"], row["ghosts_after"]) == (report["ghosts_before"], 0)
        assert 90 < row["kept_percent"] <= 100
    assert summary["scans_built"] == 3 * FRAMES and summary["scans_per_second"] > 0
    # The corrupt drive: its file and frame named, no folder, nothing left half-written.
    assert broken["status"] == "failed" and "000003.bin" in broken["error"], broken
    assert "multiple of 16" in broken["error"]
    assert not (many / corrupt.name).exists() and no_leftovers(many) == []
    # Again: every drive's complete output is there, so none is built.
    again = build_many(drives, many, settings(), progress=False)
    assert [row["status"] for row in again["rows"]] == ["skipped"] * 3
    assert [row["ghosts_before"] for row in again["rows"]] == [r["ghosts_before"] for r in rows]


@pytest.mark.slow  # the default run's test above holds a corrupt drive too
def test_a_corrupt_drive_is_reported_and_overwrite_rebuilds(drives, corrupt, local_ray, tmp_path):
    first = build_many([corrupt, drives[1]], tmp_path, settings(), cpus_per_drive=1, progress=False)
    broken, good = first["rows"]
    assert broken["status"] == "failed" and "000003.bin" in broken["error"], broken
    assert good["status"] == "built" and (tmp_path / drives[1].name / "static_map.ply").is_file()
    assert not (tmp_path / "broken").exists() and no_leftovers(tmp_path) == []
    assert json.loads((tmp_path / "summary.json").read_text())["failed"] == 1
    run_id = json.loads((tmp_path / drives[1].name / "report.json").read_text())["run_id"]
    again = build_many(drives[1:2], tmp_path, settings(), overwrite=True, progress=False)
    assert again["rows"][0]["status"] == "built"
    assert json.loads((tmp_path / drives[1].name / "report.json").read_text())["run_id"] != run_id


@pytest.mark.slow  # a second Ray worker to start (about 10 s)
def test_a_killed_ray_worker_is_retried_and_its_drive_completes(
    drives, local_ray, tmp_path, monkeypatch
):
    marker = tmp_path / "died-once"
    monkeypatch.setenv(CRASH_ENV, f"write:{marker}")  # the first build to write dies there
    summary = build_many(
        drives[:2], tmp_path / "many", settings(), cpus_per_drive=1, progress=False
    )
    assert marker.exists()  # one worker died mid-write...
    assert [row["status"] for row in summary["rows"]] == ["built", "built"]  # ...and was retried
    assert no_leftovers(tmp_path / "many") == []
    for drive in drives[:2]:
        assert (tmp_path / "many" / drive.name / "static_map.ply").is_file()


@pytest.mark.slow  # two spawned processes (about 15 s)
def test_without_ray_a_process_pool_retries_a_dead_process(drives, tmp_path, monkeypatch):
    marker = tmp_path / "died-once"
    monkeypatch.setenv(CRASH_ENV, f"write:{marker}")
    summary = build_many(drives[:1], tmp_path / "many", settings(), processes=True, progress=False)
    assert summary["backend"] == "processes" and marker.exists()
    row = summary["rows"][0]
    assert row["status"] == "built" and row["attempts"] == 2
    assert no_leftovers(tmp_path / "many") == []


def test_two_drives_of_one_name_and_a_foreign_folder_are_refused_before_any_work(tmp_path):
    from staticmap.errors import DataError

    for name in ("a/drive", "b/drive", "c/other"):
        (tmp_path / name).mkdir(parents=True)
    with pytest.raises(DataError, match="two drives are named 'drive'"):
        build_many([tmp_path / "a/drive", tmp_path / "b/drive"], tmp_path / "out", progress=False)
    (tmp_path / "out" / "other").mkdir(parents=True)
    (tmp_path / "out" / "other" / "notes.txt").write_text("the user's own")
    summary = build_many([tmp_path / "c/other"], tmp_path / "out", overwrite=True, progress=False)
    row = summary["rows"][0]
    assert summary["backend"] == "nothing to build" and row["status"] == "failed"
    assert "--overwrite replaces only" in row["error"]
    assert (tmp_path / "out" / "other" / "notes.txt").read_text() == "the user's own"


def test_each_drive_gets_kiss_icp_threads_for_its_cpus_unless_given():
    from staticmap.pipeline.config import BuildConfig
    from staticmap.pipeline.many.batch import drive_settings

    odometry = drive_settings(None, 1)["poses"]["chain"]["odometry"]
    assert odometry == {"max_num_threads": 1}
    given = BuildConfig.model_validate({"poses": {"chain": {"odometry": {"max_num_threads": 3}}}})
    assert drive_settings(given, 2)["poses"]["chain"]["odometry"]["max_num_threads"] == 3
    settings = BuildConfig.model_validate(drive_settings(None, 2.5))  # a valid build config
    assert settings.poses.chain.odometry.max_num_threads == 2
