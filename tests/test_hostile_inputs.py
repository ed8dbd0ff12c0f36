"""What a hostile but realistic user tries, each a one-line error before any work (issue 15)."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.config import load_config
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.errors import DataError
from staticmap.io.pcd import read_pcd, write_pcd
from staticmap.pipeline.config import BuildConfig
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    config = SimulationConfig(frames=4, seed=6, sensor=SensorConfig(beams=16, columns=256))
    return write_semantic_kitti(
        tmp_path_factory.mktemp("hostile") / "sim", simulate(config), progress=False
    )


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "from staticmap.cli import main; main()", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_unknown_config_keys_suggest_the_right_name(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("integrator:\n  voxel_sise: 0.2\n")
    with pytest.raises(
        DataError,
        match=r"c.yaml: unknown config key 'integrator.voxel_sise'; "
        r"did you mean 'integrator.voxel_size'\?",
    ):
        load_config(BuildConfig, config)
    config.write_text("poses:\n  chain:\n    odometry:\n      max_rang: 50\n")
    with pytest.raises(DataError, match="did you mean 'poses.chain.odometry.max_range'"):
        load_config(BuildConfig, config)
    config.write_text("zzz: 1\n")
    with pytest.raises(DataError, match="unknown config key 'zzz'; known keys here: labeler"):
        load_config(BuildConfig, config)


def test_a_binary_config_is_a_one_line_error(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_bytes(b"integrator:\n  \xff\xfe\x00\x81 voxel\n")
    done = cli("build", str(tmp_path / "seq"), "--out", str(tmp_path / "o"), "-c", str(config))
    assert done.returncode == 2
    assert (
        done.stderr.strip() == f"error: {config}: cannot read the config: not UTF-8 text "
        "(a binary file?)"
    )


def test_a_fifo_named_like_a_scan_is_an_error_not_a_hang(sim, tmp_path):
    copy = tmp_path / "seq"
    subprocess.run(["cp", "-r", str(sim), str(copy)], check=True)
    (copy / "velodyne" / "000002.bin").unlink()
    os.mkfifo(copy / "velodyne" / "000002.bin")
    with pytest.raises(DataError, match=r"000002.bin: frame 2: not a regular file \(a FIFO"):
        open_sequence(copy)
    done = cli("info", str(copy))  # used to block forever on the FIFO
    assert done.returncode == 2 and "not a regular file" in done.stderr


def test_a_pcd_whose_points_hide_part_of_its_data_is_refused(tmp_path):
    path = tmp_path / "a.pcd"
    xyz = np.arange(30, dtype=np.float32).reshape(10, 3)
    write_pcd(path, {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    raw = path.read_bytes()
    path.write_bytes(raw.replace(b"POINTS 10", b"POINTS 6").replace(b"WIDTH 10", b"WIDTH 6"))
    with pytest.raises(DataError, match="POINTS 6 but the data holds 10 points"):
        read_pcd(path)
    path.write_bytes(raw.replace(b"POINTS 10", b"POINTS 6"))
    with pytest.raises(DataError, match=r"POINTS 6 but WIDTH x HEIGHT 10 x 1 = 10"):
        read_pcd(path)


def test_weights_without_the_mambamos_labeler_is_an_error(sim, tmp_path):
    result = CliRunner().invoke(
        app,
        [
            "build",
            str(sim),
            "--out",
            str(tmp_path / "o"),
            "--labeler",
            "none",
            "--weights",
            str(tmp_path / "w.pt"),
        ],
    )
    assert isinstance(result.exception, DataError)
    assert "--weights is for the mambamos labeler, not 'none'" in str(result.exception)
    assert not (tmp_path / "o").exists()


def test_poses_and_simulate_check_their_output_before_the_work(sim, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    done = cli("poses", str(sim), "--out", str(blocker / "runs"))
    assert done.returncode == 2 and "is a file, not a folder" in done.stderr
    assert "odometry" not in done.stderr  # refused before the odometry ran
    done = cli("simulate", str(blocker), "--frames", "2")
    assert done.returncode == 2 and "exists and is not a folder" in done.stderr
    assert blocker.read_text() == "mine"


def test_a_full_disk_is_a_one_line_error_and_leaves_nothing(sim, tmp_path, monkeypatch, capsys):
    import staticmap.pipeline.outputs as outputs
    from staticmap.cli import main

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "x.ply"))

    monkeypatch.setattr(outputs, "PlyWriter", full)
    out = tmp_path / "map"
    monkeypatch.setattr(
        sys,
        "argv",
        [
            "staticmap",
            "build",
            str(sim),
            "--out",
            str(out),
            "--labeler",
            "none",
            "--poses",
            "ground-truth",
        ],
    )
    with pytest.raises(SystemExit) as exit:
        main()
    assert exit.value.code == 2
    assert (
        capsys.readouterr().err.strip().splitlines()[-1]
        == f"error: {out}: cannot write the output (No space left on device writing x.ply); "
        "the previous contents are unchanged"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no raw_map.ply, no work folder


def test_overwrite_never_replaces_a_folder_that_holds_the_input(sim):
    from staticmap.pipeline.build import build_static_map

    with pytest.raises(DataError, match="the output folder holds the input"):
        build_static_map(
            open_sequence(sim), BuildConfig(), sim.parent, overwrite=True, progress=False
        )
    assert len(open_sequence(sim)) == 4
