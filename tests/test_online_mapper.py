"""OnlineMapper: scans in one at a time, causal labels, maps now, save and close."""

from __future__ import annotations

import json

import numpy as np
import pytest

import staticmap
from mambamos.labels import is_moving
from staticmap.errors import DataError
from staticmap.labelers.causal import CausalLabels
from staticmap.pipeline.files import FILES
from staticmap.pipeline.online_config import OnlineConfig
from staticmap.scan import Scan

FRAMES, BEAMS, COLUMNS = 8, 16, 360  # the rosbag tests' drive: simulated once


def oracle_config(**online) -> OnlineConfig:
    return OnlineConfig(labeler={"name": "oracle"}, online=online)


@pytest.fixture
def scans(simulated_scans):
    return simulated_scans(FRAMES, BEAMS, COLUMNS)


def feed(mapper, scans, poses: bool = True):
    return [
        mapper.add(
            s.points,
            timestamp=s.timestamp,
            intensity=s.intensity,
            pose=s.pose if poses else None,
            labels=s.labels,
        )
        for s in scans
    ]


def test_add_gives_the_pose_and_the_labels_at_once_and_the_map_grows(scans):
    with staticmap.OnlineMapper(oracle_config(), weights=None) as mapper:
        first = feed(mapper, scans[:6])
        raw_early = len(mapper.raw_map())
        results = first + feed(mapper, scans[6:])
        raw, static = mapper.raw_map(), mapper.static_map()
    for scan, result in zip(scans, results):
        np.testing.assert_allclose(result.pose, scan.pose)
        assert list(result.labels) == [scan.index]  # the oracle settles each scan at once
        assert result.moving.shape == (len(scan.points),)
        cropped = np.linalg.norm(scan.points, axis=1) <= 1.0
        truth = is_moving(scan.labels) & ~cropped
        np.testing.assert_array_equal(result.moving & ~cropped, truth)
        assert result.seconds > 0
    assert 0 < raw_early < len(raw)
    assert raw.shape[1] == 3 and raw.dtype == np.float32
    moving_points = sum(int(is_moving(s.labels).sum()) for s in scans)
    assert moving_points > 0 and len(static) < len(raw)


def test_save_writes_the_files_of_a_build_with_the_latency(scans, tmp_path):
    out = tmp_path / "map"
    with staticmap.OnlineMapper(oracle_config(), weights=None) as mapper:
        feed(mapper, scans)
        mapper.close()
        report = mapper.save(out)
        assert report["online"]["latency"]["scans"] == FRAMES
        static = mapper.static_map()
        with pytest.raises(DataError, match="not empty|refus|overwrite"):
            mapper.save(out)
    for name in ("static map", "raw map", "poses", "poses (TUM)", "report", "config", "picture"):
        assert (out / FILES[name]).is_file(), name
    labels = sorted((out / FILES["labels"]).glob("*.label"))
    assert len(labels) == FRAMES
    assert np.fromfile(labels[3], np.uint32).size == len(scans[3].points)
    saved = json.loads((out / FILES["report"]).read_text())
    assert saved["online"]["latency"]["scans"] == FRAMES
    assert saved["online"]["closed"] and saved["static_points"] == len(static)
    assert saved["DA"] > 50 and saved["SA"] > 95  # oracle labels: the movers leave the map
    poses = np.loadtxt(out / FILES["poses"]).reshape(-1, 3, 4)
    np.testing.assert_allclose(poses[5], scans[5].pose[:3], atol=1e-6)
    assert not [p for p in tmp_path.iterdir() if p.name != "map"]  # no work folder left


def box_then_gone(frames: int = 8) -> list[np.ndarray]:
    """A wall 20 m ahead of a sensor that stands still, and a box 10 m ahead in the first
    three scans only: the later scans' rays pass where it stood."""
    y, z = np.meshgrid(np.arange(-2, 2, 0.03), np.arange(-1, 1, 0.03))
    wall = np.column_stack([np.full(y.size, 20.0), y.ravel(), z.ravel()])
    y, z = np.meshgrid(np.arange(-0.3, 0.3, 0.03), np.arange(-0.3, 0.3, 0.03))
    box = np.column_stack([np.full(y.size, 10.0), y.ravel(), z.ravel()])
    return [np.concatenate([wall, box]) if k < 3 else wall for k in range(frames)]


def test_free_space_as_the_scans_come_removes_what_later_rays_pass_through():
    config = OnlineConfig(
        labeler={"name": "none"}, ground={"enabled": False}, online={"final_pass": False}
    )
    with staticmap.OnlineMapper(config, weights=None) as mapper:
        for k, points in enumerate(box_then_gone()):
            mapper.add(points.astype(np.float32), timestamp=0.1 * k, pose=np.eye(4))
            if k == 2:
                assert (mapper.static_map()[:, 0] < 15).sum() > 0  # the box, not yet seen through
        static, raw = mapper.static_map(), mapper.raw_map()
        mapper.close()  # no final pass: the window's decisions as they stood
    assert (raw[:, 0] < 15).sum() > 0
    assert (static[:, 0] < 15).sum() == 0  # the box is gone from the static map
    assert (static[:, 0] > 15).sum() > 0.9 * (raw[:, 0] > 15).sum()  # the wall stays


def run_network(scans, background: bool):
    """Six scans through MambaMOS at stride 4; the maps and labels, checked on the way."""
    config = OnlineConfig(labeler={"stride": 4, "window": 8}, online={"background": background})
    with staticmap.OnlineMapper(config) as mapper:
        results = feed(mapper, scans[:6], poses=False)
        if not background:  # in order: the window ending at scan 3 settles scans 0-3
            assert [sorted(r.labels) for r in results] == [[], [], [], [0, 1, 2, 3], [], []]
            assert mapper.causal.waiting == 2
        # every scan's geometry but the newest (it goes in during the next add, map or close)
        assert len(mapper.integrator.scans) == 5
        assert len(mapper.raw_map()) < mapper.integrator.stored_points  # waiting: left out
        assert len(mapper.integrator.scans) == 6  # the map took the newest in first
        mapper.close()
        assert mapper.causal.waiting == 0
        assert len(mapper.raw_map()) == mapper.integrator.stored_points
        with pytest.raises(RuntimeError, match="closed"):
            mapper.add(scans[6].points)
        return mapper.static_map(), {k: v for r in results for k, v in r.labels.items()}


def test_close_settles_the_scans_that_wait_for_their_window(scans):
    run_network(scans, background=False)


@pytest.mark.slow
def test_the_network_in_a_thread_changes_no_label_and_no_map(scans):
    static, labels = run_network(scans, background=False)
    static_thread, labels_thread = run_network(scans, background=True)
    for k in labels_thread:
        np.testing.assert_array_equal(labels_thread[k], labels[k])
    np.testing.assert_array_equal(static_thread, static)


def test_causal_windows_never_hold_a_later_scan():
    seen: list[list[int]] = []

    class Recorder:
        name, needs_labels = "recorder", False

        def predict(self, window, poses):
            seen.append([s.index for s in window])
            return [np.full(len(s), 0.9) for s in window]

    causal = CausalLabels(Recorder(), window=3, stride=2)
    settled = {}
    for k in range(7):
        scan = Scan(np.zeros((2, 3), np.float32), index=k)
        for done, log_odds in causal.push(scan, np.eye(4)):
            assert done.index <= k and done.index not in settled
            settled[done.index] = (k, log_odds)
    assert seen == [[1, 0], [3, 2, 1], [5, 4, 3]]  # newest first, ending at the pushed scan
    assert causal.waiting == 1
    for done, _ in causal.finish():
        settled[done.index] = (7, None)
    assert sorted(settled) == list(range(7))
    assert [settled[k][0] for k in range(6)] == [1, 1, 3, 3, 5, 5]
    assert settled[0][1][0] == pytest.approx(np.log(0.9 / 0.1), rel=1e-4)


@pytest.mark.parametrize(
    "bad, message",
    [
        (dict(points=np.zeros((10, 4))), r"shape \(10, 4\), expected \(N, 3\)"),
        (dict(points=np.zeros(30)), r"shape \(30,\)"),
        (dict(nan=True), "1 of .* points have NaN or inf"),
        (dict(timestamp=0.05), "goes back"),
        (dict(timestamp=float("nan")), "not finite"),
        (dict(intensity=np.zeros(3)), "intensity has 3 entries"),
        (dict(pose=np.eye(3)), r"pose has shape \(3, 3\)"),
        (dict(pose=None), "give a pose with every scan or none"),
        (dict(pose=np.diag([2.0, 1, 1, 1])), "not a rotation"),
    ],
)
def test_bad_input_is_refused_naming_the_frame(scans, bad, message):
    with staticmap.OnlineMapper(oracle_config(), weights=None) as mapper:
        feed(mapper, scans[:2])
        scan = scans[2]
        points = bad.get("points", scan.points.copy())
        if bad.get("nan"):
            points[5, 1] = np.nan
        with pytest.raises(DataError, match=message) as error:
            mapper.add(
                points,
                timestamp=bad.get("timestamp", scan.timestamp),
                intensity=bad.get("intensity"),
                pose=bad.get("pose", scan.pose),
                labels=scan.labels if points.shape == scan.points.shape else None,
            )
        assert "frame 2" in str(error.value)
        assert len(mapper) == 2  # nothing of the refused scan stays
        mapper.add(scan.points, timestamp=scan.timestamp, pose=scan.pose, labels=scan.labels)
        assert len(mapper) == 3
