"""The online free-space window lets the voxels it decided go, and keeps their decision."""

from __future__ import annotations

import numpy as np
import pytest

import staticmap
from staticmap.integrator import local_window
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.store import read_rays
from staticmap.pipeline.online_config import OnlineConfig
from tests.test_online_mapper import BEAMS, COLUMNS, box_then_gone


@pytest.fixture
def scans_with_poses(simulated_scans):
    return simulated_scans(6, BEAMS, COLUMNS)


def test_a_voxel_seen_void_leaves_the_window_and_stays_removed():
    config = OnlineConfig(
        labeler={"name": "none"},
        ground={"enabled": False},
        online={"final_pass": False, "refresh": 2, "background": False},
    )
    scans = box_then_gone(frames=12)
    box = scans[0][scans[0][:, 0] < 15]
    with staticmap.OnlineMapper(config, weights=None) as mapper:
        for k, points in enumerate(scans):
            mapper.add(points.astype(np.float32), timestamp=0.1 * k, pose=np.eye(4))
        mapper.static_map()  # the newest scan in
        integrator = mapper.integrator
        box_ids = integrator.index.lookup(np.unique(voxel_keys(box, 0.1)))
        assert (box_ids >= 0).all()
        window = mapper.space.ids
        assert not np.isin(box_ids, window).any()  # decided: out of the window
        assert len(window) > 0.9 * (len(integrator.index) - len(box_ids))  # the wall stays in
        assert integrator.flags.of("void", box_ids).all()  # its decision kept
        static = mapper.static_map()
        mapper.close()
    assert (static[:, 0] < 15).sum() == 0
    assert (static[:, 0] > 15).sum() > 0


def test_void_flags_only_turn_on():
    config = OnlineConfig(
        labeler={"name": "none"},
        ground={"enabled": False},
        online={"final_pass": False, "refresh": 1, "background": False},
    )
    with staticmap.OnlineMapper(config, weights=None) as mapper:
        flags = []
        for k, points in enumerate(box_then_gone(frames=10)):
            mapper.add(points.astype(np.float32), timestamp=0.1 * k, pose=np.eye(4))
            mapper.static_map()
            flags.append(mapper.integrator.flags.whole("void"))
        mapper.close()
    for before, after in zip(flags, flags[1:]):
        assert not (before & ~after[: len(before)]).any()
    assert flags[-1].any()


def test_the_hits_keys_from_the_stored_points_are_the_index_keys(scans_with_poses):
    config = OnlineConfig(labeler={"name": "none"}, online={"final_pass": False})
    with staticmap.OnlineMapper(config, weights=None) as mapper:
        for scan in scans_with_poses:
            mapper.add(scan.points, timestamp=scan.timestamp, pose=scan.pose)
        mapper.static_map()
        integrator = mapper.integrator
        for index in integrator.scans:
            points, voxel, _ = read_rays(integrator.store.scan_file(index))
            np.testing.assert_array_equal(
                voxel_keys(points, integrator.config.voxel_size),
                integrator.voxel_keys.gather(voxel),
            )


def test_common_rows_match_the_keys_both_windows_track(monkeypatch):
    monkeypatch.setattr(local_window, "ROWS_CHUNK", 3)  # several chunks
    old = np.array([1, 4, 5, 9, 12], np.int64)
    new = np.array([0, 1, 5, 6, 9, 13, 14], np.int64)
    rows, old_rows = local_window.common_rows(old, new)
    np.testing.assert_array_equal(new[rows], old[old_rows])
    np.testing.assert_array_equal(new[rows], [1, 5, 9])
    assert rows.dtype == old_rows.dtype == np.int32
    assert len(local_window.common_rows(old[:0], new)[0]) == 0


def test_a_decided_neighbour_counts_as_seen_free_in_a_new_window():
    config = IntegratorConfig(pose_error=1, min_free_scans=1)
    decided, new = voxel_keys(np.array([[0.05, 0.05, 0.05], [0.15, 0.05, 0.05]]), 0.1)
    window = local_window.next_window(
        np.array([new]), np.array([1], np.int32), config, None, None, np.array([decided])
    )
    window.carry(None)
    tracked, tally = window.space.tracked, window.space.free_scans
    assert decided in tracked and new in tracked
    assert tally[np.searchsorted(tracked, decided)] == 1  # its tally left with it: seen free
    assert tally.sum() == 1  # the others start unseen
