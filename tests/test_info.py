import json

import numpy as np
import pytest
from typer.testing import CliRunner

from staticmap import DataError, Scan
from staticmap.cli.app import app
from staticmap.datasets import write_dynamicmap, write_semantic_kitti
from staticmap.info import sequence_info


def scans():
    pose = np.eye(4)
    labels = [
        np.array([9, 9, 252, 0, 40, 40], np.uint32),
        np.array([254 | (2 << 16), 10, 1], np.uint32),
    ]
    out = []
    for i, lab in enumerate(labels):
        pose = pose.copy()
        pose[0, 3] = 3.0 * i
        out.append(
            Scan(
                points=np.arange(3 * len(lab)).reshape(-1, 3),
                labels=lab,
                pose=pose,
                index=i,
                timestamp=0.1 * i,
            )
        )
    return out


def test_sequence_info_counts_and_histogram(tmp_path):
    write_semantic_kitti(tmp_path / "s", scans(), progress=False)
    info = sequence_info(tmp_path / "s", progress=False)
    assert info["format"] == "semantic-kitti" and info["scans"] == 2
    assert info["points_per_scan"] == {"min": 3, "mean": 4.5, "max": 6}
    assert info["has_labels"] and info["has_poses"]
    assert {row["name"]: row["points"] for row in info["labels"]} == {
        "unlabeled": 1,
        "outlier": 1,
        "static": 2,
        "car": 1,
        "road": 2,
        "moving-car": 1,
        "moving-person": 1,
    }
    assert info["labelled_points"] == 7 and info["moving_points"] == 2
    assert info["moving_fraction"] == pytest.approx(2 / 7)
    assert info["trajectory_length_m"] == pytest.approx(3.0)


def test_info_of_dynamicmap_reports_ground_truth_map(tmp_path):
    write_dynamicmap(tmp_path / "d", scans(), progress=False)
    info = sequence_info(tmp_path / "d", progress=False)
    assert (
        info["format"] == "dynamicmap"
        and not info["has_labels"]
        and info["moving_fraction"] is None
    )
    assert info["ground_truth_map"] == {"points": 9, "dynamic_points": 2, "dynamic_fraction": 2 / 9}


def test_info_command_table_and_json(tmp_path):
    write_semantic_kitti(tmp_path / "root" / "sequences" / "03", scans(), progress=False)
    runner = CliRunner()
    result = runner.invoke(app, ["info", str(tmp_path / "root"), "--sequence", "3", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["scans"] == 2 and data["format"] == "semantic-kitti"
    result = runner.invoke(app, ["info", str(tmp_path / "root" / "sequences" / "03")])
    assert result.exit_code == 0, result.output
    assert "semantic-kitti" in result.stdout and "moving-person" in result.stdout
    assert "28.57 %" in result.stdout  # moving fraction 2/7
    result = runner.invoke(app, ["info", str(tmp_path / "root")])
    assert isinstance(result.exception, DataError) and "choose a sequence id" in str(
        result.exception
    )


def test_info_says_when_it_assumed_the_scan_times_and_what_the_format_is(tmp_path):
    """Scans without times.txt: the duration is a guess at 10 Hz, and info says so."""
    import numpy as np

    from staticmap.cli.info import FORMATS
    from staticmap.info import sequence_info
    from staticmap.io.kitti import write_bin, write_times

    scans = tmp_path / "seq" / "velodyne"
    scans.mkdir(parents=True)
    for k in range(3):
        write_bin(scans / f"{k:06d}.bin", np.random.default_rng(k).normal(size=(50, 3)) * 10)
    info = sequence_info(tmp_path / "seq", progress=False)
    assert info["timestamps_assumed"] and info["format"] in FORMATS
    write_times(tmp_path / "seq" / "times.txt", np.array([0.0, 0.1, 0.2]))
    assert not sequence_info(tmp_path / "seq", progress=False)["timestamps_assumed"]
