"""Scan folders (ply/pcd/bin/npy) and the DynamicMap layout: round trips and bad input."""

import logging

import numpy as np
import pytest

from mambamos.labels import is_moving
from staticmap import DataError, Scan, open_sequence
from staticmap.datasets import write_dynamicmap, write_scan_folder
from staticmap.datasets.dynamicmap import pose_to_viewpoint, viewpoint_to_pose
from staticmap.io.pcd import read_pcd, write_pcd


def make_scans(count=3, seed=0):
    rng = np.random.default_rng(seed)
    scans = []
    for i in range(count):
        n = int(rng.integers(50, 120))
        angle = rng.uniform(-np.pi, np.pi)
        pose = np.eye(4)
        pose[:3, :3] = [
            [np.cos(angle), 0, np.sin(angle)],
            [0, 1, 0],
            [-np.sin(angle), 0, np.cos(angle)],
        ]
        pose[:3, 3] = rng.normal(size=3) * 50
        scans.append(
            Scan(
                points=rng.normal(size=(n, 3)) * 20,
                intensity=rng.random(n),
                labels=rng.choice([9, 10, 40, 251, 252, 259, 260], n)
                | (rng.integers(0, 5, n) << 16),
                times=rng.random(n) * 0.1,
                pose=pose,
                index=i,
                timestamp=0.1 * i + 5.0,
            )
        )
    return scans


@pytest.mark.parametrize("fmt", ["ply", "pcd"])
def test_ply_and_pcd_folders_round_trip(tmp_path, fmt):
    scans = make_scans()
    write_scan_folder(tmp_path / fmt, scans, fmt=fmt, progress=False)
    seq = open_sequence(tmp_path / fmt)
    assert seq.format == f"{fmt}-folder" and len(seq) == 3 and seq.has_labels
    for got, want in zip(seq, scans):
        np.testing.assert_array_equal(got.points, want.points)
        np.testing.assert_array_equal(got.intensity, want.intensity)
        np.testing.assert_array_equal(got.labels, want.labels)
        np.testing.assert_array_equal(got.times, want.times)
        np.testing.assert_allclose(got.pose, want.pose, atol=1e-6)
        assert got.timestamp == pytest.approx(want.timestamp)


@pytest.mark.parametrize("fmt", ["bin", "npy"])
def test_bin_and_npy_folders_keep_points_intensity_poses(tmp_path, fmt):
    scans = make_scans(2)
    write_scan_folder(tmp_path / fmt, scans, fmt=fmt, progress=False)
    seq = open_sequence(tmp_path / fmt)
    assert seq.format == f"{fmt}-folder" and not seq.has_labels
    for got, want in zip(seq, scans):
        np.testing.assert_array_equal(got.points, want.points)
        np.testing.assert_array_equal(got.intensity, want.intensity)
        np.testing.assert_allclose(got.pose, want.pose, atol=1e-6)
        assert got.labels is None


def test_npy_without_intensity_and_bad_shape(tmp_path):
    np.save(tmp_path / "a.npy", np.ones((4, 3)))
    np.save(tmp_path / "b.npy", np.ones((4, 5)))
    seq = open_sequence(tmp_path)
    assert seq[0].intensity is None and seq.poses is None
    with pytest.raises(DataError, match=r"b\.npy: frame 1: expected an \(N, 3\) or \(N, 4\)"):
        seq[1]


def test_folder_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(
        DataError, match="empty: no scans found in this folder, expected one of: velodyne"
    ):
        open_sequence(tmp_path / "empty")
    (tmp_path / "empty" / "notes.txt").write_text("hello")
    with pytest.raises(DataError, match="no scans found"):
        open_sequence(tmp_path / "empty")
    with pytest.raises(DataError, match="no such file or folder"):
        open_sequence(tmp_path / "missing")
    write_scan_folder(tmp_path / "mixed", make_scans(2), fmt="ply", progress=False)
    np.save(tmp_path / "mixed" / "x.npy", np.ones((2, 3)))
    with pytest.raises(DataError, match="several formats"):
        open_sequence(tmp_path / "mixed")


def test_folder_poses_checked_at_open_and_pcd_without_xyz(tmp_path):
    out = write_scan_folder(tmp_path / "s", make_scans(3), fmt="pcd", progress=False)
    lines = (out / "poses.txt").read_text().splitlines()
    (out / "poses.txt").write_text(lines[0] + "\n")
    with pytest.raises(DataError, match=r"poses\.txt: frame 1: 1 poses for 3 scans"):
        open_sequence(out)
    (out / "poses.txt").unlink()
    write_pcd(out / "000001.pcd", {"a": np.zeros(3, np.float32)})
    with pytest.raises(DataError, match=r"000001\.pcd: frame 1: no x/y/z field"):
        open_sequence(out)[1]
    (out / "000002.pcd").write_bytes(
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 9\nDATA binary\n\0\0"
    )
    with pytest.raises(DataError, match=r"000002\.pcd: frame 2: truncated PCD data"):
        open_sequence(out)[2]


def test_nan_points_in_ply_dropped_with_matching_columns(tmp_path, caplog):
    scan = make_scans(1)[0]
    scan.points[5, 1] = np.nan
    write_scan_folder(tmp_path / "s", [scan], fmt="ply", progress=False)
    with caplog.at_level(logging.WARNING):
        got = open_sequence(tmp_path / "s")[0]
    keep = np.arange(len(scan)) != 5
    np.testing.assert_array_equal(got.points, scan.points[keep])
    np.testing.assert_array_equal(got.times, scan.times[keep])
    np.testing.assert_array_equal(got.labels, scan.labels[keep])
    assert "000000.ply: frame 0: dropped 1 of" in caplog.text


def test_viewpoint_pose_conversion():
    pose = make_scans(1)[0].pose
    np.testing.assert_allclose(viewpoint_to_pose(pose_to_viewpoint(pose)), pose, atol=1e-12)
    np.testing.assert_allclose(viewpoint_to_pose([1, 2, 3, 1, 0, 0, 0])[:3, 3], [1, 2, 3])


def test_dynamicmap_round_trip_and_ground_truth(tmp_path):
    scans = make_scans()
    out = write_dynamicmap(tmp_path / "dm", scans, progress=False)
    frame, viewpoint = read_pcd(out / "pcd" / "000001.pcd")
    np.testing.assert_array_equal(frame["intensity"], is_moving(scans[1].labels).astype(np.float32))
    np.testing.assert_allclose(viewpoint_to_pose(viewpoint), scans[1].pose, atol=1e-9)
    seq = open_sequence(out)
    assert seq.format == "dynamicmap" and len(seq) == 3 and not seq.has_labels
    np.testing.assert_allclose(seq.poses, np.stack([s.pose for s in scans]), atol=1e-6)
    for got, want in zip(seq, scans):
        assert got.intensity is None and got.labels is None
        np.testing.assert_allclose(got.points, want.points, atol=1e-4)  # float32 world coords
        np.testing.assert_allclose(got.pose, want.pose, atol=1e-6)
    points, dynamic = seq.ground_truth_map()
    np.testing.assert_array_equal(points, np.concatenate([s.world_points() for s in scans]))
    np.testing.assert_array_equal(dynamic, np.concatenate([is_moving(s.labels) for s in scans]))
    assert 0 < dynamic.mean() < 1


def test_dynamicmap_reader_never_reads_frame_intensity(tmp_path):
    scans = make_scans(1)
    out = write_dynamicmap(tmp_path / "dm", scans, progress=False)
    write_pcd(
        out / "pcd" / "000000.pcd",
        {"x": np.zeros(2, np.float32), "y": np.ones(2, np.float32), "z": np.ones(2, np.float32)},
        viewpoint=pose_to_viewpoint(scans[0].pose),
    )
    got = open_sequence(out)[0]  # no intensity field at all: still readable
    assert got.intensity is None and len(got) == 2


def test_dynamicmap_bad_viewpoint_and_missing_ground_truth(tmp_path):
    out = write_dynamicmap(tmp_path / "dm", make_scans(2), progress=False)
    (out / "gt_cloud.pcd").unlink()
    with pytest.raises(DataError, match="gt_cloud.pcd: no ground-truth map"):
        open_sequence(out).ground_truth_map()
    write_pcd(out / "pcd" / "000001.pcd", {"x": np.zeros(1, np.float32)}, viewpoint=np.zeros(7))
    with pytest.raises(DataError, match=r"000001\.pcd: frame 1: VIEWPOINT is not a pose"):
        open_sequence(out)
    with pytest.raises(ValueError, match="frame 0 has no pose"):
        write_dynamicmap(tmp_path / "x", [Scan(points=np.zeros((2, 3)))], progress=False)
