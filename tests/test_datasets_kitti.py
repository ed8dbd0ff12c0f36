import logging

import numpy as np
import pytest

from staticmap import DataError, Scan, Sequence, open_sequence
from staticmap.datasets import write_semantic_kitti
from staticmap.io import kitti


def random_pose(rng):
    angle = rng.uniform(-np.pi, np.pi)
    pose = np.eye(4)
    pose[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    pose[:3, 3] = rng.normal(size=3) * 50
    return pose


def make_scans(count=3, seed=0, labels=True, poses=True):
    rng = np.random.default_rng(seed)
    scans = []
    for i in range(count):
        n = int(rng.integers(50, 120))
        scans.append(
            Scan(
                points=rng.normal(size=(n, 3)) * 20,
                intensity=rng.random(n),
                labels=(
                    (rng.choice([9, 10, 40, 252, 254], n) | (rng.integers(0, 5, n) << 16))
                    if labels
                    else None
                ),
                pose=random_pose(rng) if poses else None,
                index=i,
                timestamp=0.1 * i + 5.0,
            )
        )
    return scans


def assert_same_scans(read, written, labels=True):
    assert len(read) == len(written)
    for got, want in zip(read, written):
        np.testing.assert_array_equal(got.points, want.points)
        np.testing.assert_array_equal(got.intensity, want.intensity)
        if labels:
            np.testing.assert_array_equal(got.labels, want.labels)
        np.testing.assert_allclose(got.pose, want.pose, atol=1e-6)
        assert got.timestamp == pytest.approx(want.timestamp)


def test_semantic_kitti_round_trip_with_non_identity_tr(tmp_path):
    scans = make_scans()
    tr = random_pose(np.random.default_rng(7))
    tr[:3, :3] = tr[:3, :3] @ np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]])  # KITTI-like axes
    out = write_semantic_kitti(tmp_path / "seq", scans, calib_tr=tr, progress=False)
    camera = kitti.read_kitti_poses(out / "poses.txt")
    np.testing.assert_allclose(
        camera, tr @ np.stack([s.pose for s in scans]) @ np.linalg.inv(tr), atol=1e-6
    )
    seq = open_sequence(out)
    assert seq.format == "semantic-kitti" and seq.has_labels and len(seq) == 3
    np.testing.assert_allclose(seq.poses, np.stack([s.pose for s in scans]), atol=1e-6)
    assert_same_scans(list(seq), scans)
    assert seq[-1].index == 2 and seq[1].source.name == "000001.bin"


def test_identity_tr_poses_txt_holds_lidar_poses_and_dataset_root(tmp_path):
    scans = make_scans(count=2, labels=False)
    write_semantic_kitti(tmp_path / "root" / "sequences" / "08", scans, progress=False)
    poses = kitti.read_kitti_poses(tmp_path / "root" / "sequences" / "08" / "poses.txt")
    np.testing.assert_allclose(poses, np.stack([s.pose for s in scans]), atol=1e-9)
    for sequence in ("08", "8", 8):
        seq = open_sequence(tmp_path / "root", sequence=sequence)
        assert len(seq) == 2 and not seq.has_labels and seq[0].labels is None
    assert len(open_sequence(tmp_path / "root" / "sequences" / "08" / "velodyne")) == 2
    with pytest.raises(DataError, match="sequence '05' not found .*available: 08"):
        open_sequence(tmp_path / "root", sequence="05")
    with pytest.raises(DataError, match="choose a sequence id .*08"):
        open_sequence(tmp_path / "root")


def test_kitti_without_poses_or_times(tmp_path):
    kitti.write_bin(tmp_path / "velodyne" / "000000.bin", np.ones((4, 3)))
    kitti.write_bin(tmp_path / "velodyne" / "000001.bin", np.ones((5, 3)))
    seq = open_sequence(tmp_path)
    assert seq.poses is None and seq[1].pose is None and seq[1].timestamp == pytest.approx(0.1)
    assert len(seq[1]) == 5 and np.all(seq[0].intensity == 0)


def test_bin_size_not_multiple_of_16(tmp_path):
    write_semantic_kitti(tmp_path / "s", make_scans(2), progress=False)
    (tmp_path / "s" / "velodyne" / "000001.bin").write_bytes(b"\0" * 40)
    seq = open_sequence(tmp_path / "s")
    with pytest.raises(
        DataError, match=r"000001\.bin: frame 1: size 40 bytes is not a multiple of 16"
    ):
        seq[1]


def test_label_count_differs_from_scan(tmp_path):
    write_semantic_kitti(tmp_path / "s", make_scans(2), progress=False)
    kitti.write_label(tmp_path / "s" / "labels" / "000000.label", np.zeros(3, np.uint32))
    with pytest.raises(
        DataError, match=r"000000\.label: frame 0: 3 labels for a scan of \d+ points"
    ):
        open_sequence(tmp_path / "s")[0]


def test_fewer_poses_than_scans_fails_at_open(tmp_path):
    out = write_semantic_kitti(tmp_path / "s", make_scans(3), progress=False)
    lines = (out / "poses.txt").read_text().splitlines()
    (out / "poses.txt").write_text("\n".join(lines[:2]) + "\n")
    with pytest.raises(DataError, match=r"poses\.txt: frame 2: 2 poses for 3 scans"):
        open_sequence(out)


def test_malformed_poses_row(tmp_path):
    out = write_semantic_kitti(tmp_path / "s", make_scans(3), progress=False)
    lines = (out / "poses.txt").read_text().splitlines()
    lines[1] = " ".join(lines[1].split()[:11])
    (out / "poses.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DataError, match=r"poses\.txt: frame 1: line 2: expected 12 numbers, got 11"
    ):
        open_sequence(out)
    lines[1] = lines[0].replace(lines[0].split()[3], "abc", 1)
    (out / "poses.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"poses\.txt: frame 1: line 2: not a number"):
        open_sequence(out)


def test_nan_points_dropped_with_warning(tmp_path, caplog):
    scan = make_scans(1)[0]
    scan.points[[3, 7]] = [np.nan, 0, np.inf]
    out = write_semantic_kitti(tmp_path / "s", [scan], progress=False)
    with caplog.at_level(logging.WARNING):
        got = open_sequence(out)[0]
    keep = np.ones(len(scan), bool)
    keep[[3, 7]] = False
    np.testing.assert_array_equal(got.points, scan.points[keep])
    np.testing.assert_array_equal(got.labels, scan.labels[keep])
    np.testing.assert_array_equal(got.intensity, scan.intensity[keep])
    assert "000000.bin: frame 0: dropped 2 of" in caplog.text


def test_writer_refuses_a_non_empty_folder(tmp_path):
    write_semantic_kitti(tmp_path / "s", make_scans(2), progress=False)
    with pytest.raises(DataError, match="not empty"):
        write_semantic_kitti(tmp_path / "s", make_scans(1), progress=False)
    write_semantic_kitti(tmp_path / "s", make_scans(1), overwrite=True, progress=False)
    assert len(open_sequence(tmp_path / "s")) == 1


def test_calib_and_times_round_trip(tmp_path):
    tr = random_pose(np.random.default_rng(3))
    kitti.write_calib(tmp_path / "calib.txt", tr)
    calib = kitti.read_calib(tmp_path / "calib.txt")
    assert sorted(calib) == ["P0", "P1", "P2", "P3", "Tr"]
    np.testing.assert_allclose(kitti.read_calib_tr(tmp_path / "calib.txt"), tr, atol=1e-12)
    times = np.array([0.0, 0.1037, 1234.5678901])
    kitti.write_times(tmp_path / "times.txt", times)
    np.testing.assert_allclose(kitti.read_times(tmp_path / "times.txt"), times, rtol=1e-9)


def test_short_times_fail_at_open_and_partial_labels_are_read(tmp_path):
    out = write_semantic_kitti(tmp_path / "s", make_scans(3), progress=False)
    assert isinstance(open_sequence(out), Sequence)
    (out / "times.txt").write_text("0.0\n0.1\n")
    with pytest.raises(DataError, match=r"times\.txt: frame 2: 2 timestamps for 3 scans"):
        open_sequence(out)
    (out / "times.txt").unlink()
    (out / "labels" / "000001.label").unlink()
    sequence = open_sequence(out)
    assert sequence.has_labels and sequence.labelled_frames == [0, 2]
    assert sequence[1].labels is None and sequence[2].labels is not None
