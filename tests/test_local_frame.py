"""UTM-scale poses build in a local frame; bad poses and grids stop with clear errors (issue 15)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from staticmap.datasets import open_sequence, write_dynamicmap, write_semantic_kitti
from staticmap.errors import DataError
from staticmap.io.kitti import read_kitti_poses
from staticmap.io.ply import read_ply, read_ply_comments
from staticmap.local_frame import read_origin
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

UTM = np.array([500_000.0, 5_400_000.0, 300.0])  # where GNSS/INS poses sit


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    config = SimulationConfig(
        frames=6, seed=4, standstill=0.0, sensor=SensorConfig(beams=16, columns=256)
    )
    path = tmp_path_factory.mktemp("local") / "sim"
    write_semantic_kitti(path, simulate(config), progress=False)
    return path


class Shifted:
    """The sequence with every pose moved by ``offset`` (as a GNSS/INS pose file would be)."""

    def __init__(self, sequence, offset, rotation=None):
        self.sequence, self.format, self.path = sequence, sequence.format, sequence.path
        self.poses = np.array(sequence.poses)
        self.poses[:, :3, 3] += offset
        if rotation is not None:
            self.poses[:, :3, :3] = rotation
        self.has_labels = sequence.has_labels

    def __len__(self):
        return len(self.sequence)

    def __getitem__(self, k):
        return dataclasses.replace(self.sequence[k], pose=self.poses[k])


def settings():
    return BuildConfig.model_validate(
        {
            "poses": {"source": "ground-truth"},
            "labeler": {"name": "oracle"},
            "output": {"picture": False},
        }
    )


def test_utm_scale_poses_build_in_a_local_frame(sim, tmp_path):
    plain = build_static_map(open_sequence(sim), settings(), tmp_path / "plain", progress=False)
    far = build_static_map(
        Shifted(open_sequence(sim), UTM), settings(), tmp_path / "utm", progress=False
    )
    origin = np.array(far["map_origin"])
    first = open_sequence(sim).poses[0, :3, 3] + UTM
    np.testing.assert_allclose(origin, np.round(first))
    assert plain["map_origin"] == [0.0, 0.0, 0.0]
    for key in ("raw_points", "static_points", "SA", "DA"):
        assert far[key] == pytest.approx(plain[key], rel=1e-3), key
    # Maps and poses.txt are in the local frame, and the PLY header says so.
    comments = read_ply_comments(tmp_path / "utm" / "static_map.ply")
    np.testing.assert_allclose(read_origin(comments), origin)
    assert "frame local: input frame minus origin" in comments
    local = read_kitti_poses(tmp_path / "utm" / "poses.txt")[:, :3, 3]
    np.testing.assert_allclose(local + origin, open_sequence(sim).poses[:, :3, 3] + UTM, atol=1e-6)
    a, b = (read_ply(tmp_path / name / "raw_map.ply") for name in ("plain", "utm"))
    shift = UTM - origin  # local = input - origin = plain + UTM - origin
    assert np.abs(np.sort(b["x"]) - np.sort(a["x"] + shift[0])).max() < 1e-3


def test_a_tiny_voxel_size_is_a_config_error_naming_the_setting(sim, tmp_path):
    config = settings().model_copy(deep=True)
    config.integrator.voxel_size = 1e-5
    with pytest.raises(DataError, match=r"frame 0: .*raise integrator.voxel_size"):
        build_static_map(open_sequence(sim), config, tmp_path / "tiny", progress=False)
    assert not (tmp_path / "tiny").exists()


def test_a_non_rotation_or_nan_pose_stops_before_any_output(sim, tmp_path):
    sheared = np.array([[1.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(DataError, match="frame 0: the pose's 3x3 block is not a rotation"):
        build_static_map(
            Shifted(open_sequence(sim), 0.0, sheared), settings(), tmp_path / "s", progress=False
        )
    broken = Shifted(open_sequence(sim), 0.0)
    broken.poses[3, 0, 3] = np.nan
    with pytest.raises(DataError, match="frame 3: the pose has NaN/inf values"):
        build_static_map(broken, settings(), tmp_path / "n", progress=False)
    assert not (tmp_path / "s").exists() and not (tmp_path / "n").exists()
    bad = tmp_path / "poses.txt"
    bad.write_text("2 0 0 0 0 1 0 0 0 0 1 0\n")
    with pytest.raises(DataError, match=r"poses.txt: frame 0: .*not a rotation"):
        read_kitti_poses(bad)


def test_a_nan_viewpoint_names_the_file_and_frame(sim, tmp_path):
    path = write_dynamicmap(tmp_path / "dm", list(open_sequence(sim))[:3], progress=False)
    frame = path / "pcd" / "000001.pcd"
    raw = frame.read_bytes()
    start = raw.index(b"VIEWPOINT")
    end = raw.index(b"\n", start)
    frame.write_bytes(raw[:start] + b"VIEWPOINT nan 0 0 1 0 0 0" + raw[end:])
    with pytest.raises(DataError, match=r"000001.pcd: frame 1: VIEWPOINT has NaN/inf values"):
        open_sequence(path)
