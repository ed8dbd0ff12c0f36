"""``staticmap build-many`` (issue 32): one build per drive on a local Ray instance, the same
outputs as ``staticmap build``; a bad drive is reported while the others finish; a worker that
dies is retried and leaves no half-written folder; a rerun skips what is built."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.datasets import write_semantic_kitti
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.many.batch import build_many
from staticmap.pipeline.stages import CRASH_ENV
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

FRAMES = 6
# Quick builds: ground-truth labels and poses, and a small sensor.
OPTIONS = ["--labeler", "oracle", "--poses", "ground-truth"]


def settings() -> BuildConfig:
    return BuildConfig.model_validate(
        {"labeler": {"name": "oracle"}, "poses": {"source": "ground-truth"}}
    )


@pytest.fixture(scope="module")
def drives(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("drives")
    made = []
    for seed in (1, 2, 3):
        config = SimulationConfig(
            frames=FRAMES, seed=seed, standstill=0.0, sensor=SensorConfig(beams=16, columns=256)
        )
        path = root / f"drive{seed}"
        write_semantic_kitti(path, simulate(config), progress=False)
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


def file_hash(path: Path) -> str:
    """sha256 of a file; a PLY's ``comment`` lines (the run id) are left out."""
    data = path.read_bytes()
    if path.suffix == ".ply":
        end = data.index(b"end_header\n") + len(b"end_header\n")
        header = b"".join(
            line for line in data[:end].splitlines(keepends=True) if not line.startswith(b"comment")
        )
        data = header + data[end:]
    return hashlib.sha256(data).hexdigest()


def hashes(out: Path) -> dict[str, str]:
    kept = ["raw_map.ply", "static_map.ply", "poses.txt", "poses_tum.txt"]
    kept += [str(p.relative_to(out)) for p in sorted((out / "labels").glob("*.label"))]
    return {name: file_hash(out / name) for name in kept}


def no_leftovers(folder: Path) -> list[str]:
    """Work folders or temporary files a killed build left (none may remain)."""
    return sorted(p.name for p in folder.rglob("*") if ".work-" in p.name or ".tmp" in p.name)


def test_build_many_on_ray_matches_three_builds_and_a_rerun_skips(drives, local_ray, tmp_path):
    runner = CliRunner()
    for drive in drives:
        done = runner.invoke(
            app, ["build", str(drive), "--out", str(tmp_path / "one" / drive.name), *OPTIONS]
        )
        assert done.exit_code == 0, done.output
    done = runner.invoke(
        app,
        [
            "build-many",
            *map(str, drives),
            "--out",
            str(tmp_path / "many"),
            "--cpus-per-drive",
            "1",
            *OPTIONS,
        ],
    )
    assert done.exit_code == 0, done.output
    assert "3 drives on ray" in done.output and "summary.json" in done.output
    summary = json.loads((tmp_path / "many" / "summary.json").read_text())
    assert summary["backend"] == "ray" and summary["built"] == 3 and summary["failed"] == 0
    for drive, row in zip(drives, summary["rows"]):
        assert hashes(tmp_path / "many" / drive.name) == hashes(tmp_path / "one" / drive.name)
        report = json.loads((tmp_path / "one" / drive.name / "report.json").read_text())
        assert row["status"] == "built" and row["scans"] == FRAMES and row["node_id"]
        assert row["ghosts_before"] == report["ghosts_before"] > 0 and row["ghosts_after"] == 0
        assert 90 < row["kept_percent"] < 100
    assert summary["scans_built"] == 3 * FRAMES and summary["scans_per_second"] > 0
    # Again: every drive's complete output is there, so none is built; --overwrite rebuilds one.
    again = build_many(drives, tmp_path / "many", settings(), progress=False)
    assert [row["status"] for row in again["rows"]] == ["skipped"] * 3
    assert again["rows"][0]["ghosts_before"] == summary["rows"][0]["ghosts_before"]
    rebuilt = build_many(
        drives[:1], tmp_path / "many", settings(), overwrite=True, progress=False, cpus_per_drive=1
    )
    assert rebuilt["rows"][0]["status"] == "built"
    assert hashes(tmp_path / "many" / drives[0].name) == hashes(tmp_path / "one" / drives[0].name)


def test_a_corrupt_drive_is_reported_and_the_others_finish(drives, corrupt, local_ray, tmp_path):
    summary = build_many(
        [corrupt, drives[1]], tmp_path, settings(), cpus_per_drive=1, progress=False
    )
    broken, good = summary["rows"]
    assert broken["status"] == "failed" and "000003.bin" in broken["error"], broken
    assert "multiple of 16" in broken["error"]
    assert good["status"] == "built" and (tmp_path / drives[1].name / "static_map.ply").is_file()
    assert not (tmp_path / "broken").exists() and no_leftovers(tmp_path) == []
    assert (
        summary["failed"] == 1
        and json.loads((tmp_path / "summary.json").read_text())["failed"] == 1
    )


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


def test_without_ray_a_process_pool_retries_a_dead_process(drives, tmp_path, monkeypatch):
    marker = tmp_path / "died-once"
    monkeypatch.setenv(CRASH_ENV, f"write:{marker}")
    summary = build_many(drives[:1], tmp_path / "many", settings(), processes=True, progress=False)
    assert summary["backend"] == "processes" and marker.exists()
    row = summary["rows"][0]
    assert row["status"] == "built" and row["attempts"] == 2
    assert no_leftovers(tmp_path / "many") == []
