"""The online free-space window lets the voxels it decided go, and keeps their decision."""

from __future__ import annotations

import numpy as np

import staticmap
from staticmap.integrator.keys import voxel_keys
from staticmap.pipeline.online_config import OnlineConfig
from tests.test_online_mapper import box_then_gone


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
