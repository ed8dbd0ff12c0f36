"""The sensor-frame crop: too-near returns, the ego box and ``ego: auto`` (staticmap.crop: view, ego)."""

import logging
from pathlib import Path

import numpy as np
import pytest
from real_data import NUSCENES_SCENES, require_kitti360, require_nuscenes

from staticmap.crop.ego import cropped_view, detect_ego_cells, ground_height
from staticmap.crop.view import CropConfig, CroppedView, crop_mask
from staticmap.scan import Scan


class Scans:
    """A minimal Sequence of sensor-frame point arrays."""

    format, poses, has_labels = "test", None, False

    def __init__(self, clouds, path="scans"):
        self.clouds, self.path = clouds, Path(path)

    def __len__(self):
        return len(self.clouds)

    def __getitem__(self, index):
        return Scan(points=self.clouds[index], index=index)


def street(rng, shift: float, wall: float | None = None) -> np.ndarray:
    """Sensor-frame points of a street passed at ``shift`` metres: the road 1.8 m below, posts
    every 4 m along both sides (they move past), and a wall ``wall`` m to the left."""
    x = rng.uniform(-30, 30, 6000)
    y = rng.uniform(-12, 12, 6000)
    road = np.c_[x, y, rng.normal(-1.8, 0.02, 6000)]
    posts = []
    for side in (-6.0, 6.0):
        for station in np.arange(-40, 40, 4.0):
            px = station - shift % 4.0
            posts.append(np.c_[np.full(30, px), np.full(30, side), np.linspace(-1.8, 1.0, 30)])
    parts = [road, *posts]
    if wall is not None:
        parts.append(
            np.c_[rng.uniform(-20, 20, 3000), np.full(3000, wall), rng.uniform(-1.5, 0.5, 3000)]
        )
    return np.concatenate(parts).astype(np.float32)


def hood(rng, count=200) -> np.ndarray:
    """Returns from a hood 1.5-2.2 m ahead, 1.2 m below the sensor."""
    return np.c_[
        rng.uniform(1.5, 2.2, count), rng.uniform(-0.8, 0.8, count), rng.normal(-1.2, 0.01, count)
    ].astype(np.float32)


def test_crop_mask_drops_near_returns_and_the_roof_box():
    points = np.array(
        [
            [0.1, 0.0, 0.0],
            [0.5, 0.5, -0.6],
            [5.0, 0.0, -1.8],
            [0.0, 0.5, -1.15],
            [0.0, 0.0, np.nan],
        ],
        np.float32,
    )
    keep = crop_mask(points, CropConfig())
    assert keep.tolist() == [False, False, True, False, False]
    assert crop_mask(points, CropConfig(ego="off", min_range=0.0)).tolist() == [
        True,
        True,
        True,
        True,
        False,
    ]


def test_cropped_scans_keep_their_input_points_marked():
    scan = Scan(
        points=np.array([[0.2, 0, 0], [4, 0, 0], [9, 0, 0]], np.float32),
        index=3,
        kept=np.array([True, False, True, True]),
    )
    view = CroppedView(Scans([]), CropConfig(), None)
    view.sequence = type(
        "One",
        (),
        {"__getitem__": lambda self, i: scan, "__len__": lambda s: 1, "has_labels": False},
    )()
    cropped = view[0]
    assert len(cropped) == 2 and cropped.kept.tolist() == [False, False, True, True]
    assert view.total_cropped == 1 and view.summary()["mode"] == "auto"
    assert cropped.per_input_point(np.array([7, 8]), fill=0).tolist() == [0, 0, 7, 8]


def test_auto_finds_the_hood_that_stays_in_place_and_not_the_street():
    rng = np.random.default_rng(0)
    clouds = [np.concatenate([street(rng, 1.3 * k), hood(rng)]) for k in range(40)]
    view = cropped_view(Scans(clouds), CropConfig())
    assert view.cells is not None
    for k in (0, 17, 39):
        scan = view[k]
        assert not (
            (scan.points[:, 0] > 1.4)
            & (scan.points[:, 0] < 2.3)
            & (np.abs(scan.points[:, 1]) < 0.9)
            & (np.abs(scan.points[:, 2] + 1.2) < 0.1)
        ).any()
    road = np.c_[rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500), np.full(500, -1.8)]
    assert crop_mask(road.astype(np.float32), CropConfig(), view.cells).all()
    assert abs(ground_height(clouds[0]) + 1.8) < 0.1


def test_auto_leaves_a_wall_beside_the_whole_drive_alone():
    rng = np.random.default_rng(1)
    clouds = [np.concatenate([street(rng, 1.3 * k, wall=3.0), hood(rng)]) for k in range(40)]
    cells = detect_ego_cells(Scans(clouds), CropConfig())
    wall = np.c_[rng.uniform(-3, 3, 500), np.full(500, 3.0), rng.uniform(-1.4, 0.4, 500)]
    assert cells is not None and not cells.contains(wall.astype(np.float32)).any()
    assert cells.contains(hood(rng)).mean() > 0.95


def test_auto_crops_nothing_beyond_the_box_for_a_standing_sensor(caplog):
    caplog.set_level(logging.INFO, logger="staticmap.crop.ego")
    rng = np.random.default_rng(2)
    clouds = [np.concatenate([street(rng, 0.0), hood(rng)]) for k in range(20)]
    assert detect_ego_cells(Scans(clouds), CropConfig()) is None
    assert "hardly moves" in caplog.text


@pytest.mark.slow
def test_simulated_self_returns_are_cropped_and_labelled_0(tmp_path):
    from staticmap.datasets import open_sequence, write_semantic_kitti
    from staticmap.io.kitti import read_label
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig
    from staticmap.simulation import SimulationConfig, simulate

    config = SimulationConfig.model_validate(
        {
            "frames": 20,
            "seed": 4,
            "standstill": 0.0,
            "sensor": {"beams": 32, "columns": 512, "max_range": 40.0, "min_range": 0.5},
            "returns": {"self_return_scans": 1.0, "self_return_share": 0.05},
        }
    )
    scans = simulate(config)
    write_semantic_kitti(tmp_path / "sim", scans, progress=False)
    body = [
        (s.points[:, 0] > -2.6)
        & (s.points[:, 0] < 2.2)
        & (np.abs(s.points[:, 1]) < 1.0)
        & (np.linalg.norm(s.points, axis=1) < 3.1)
        for s in scans
    ]
    assert sum(int(b.sum()) for b in body) > 200
    settings = BuildConfig.model_validate(
        {
            "poses": {"source": "ground-truth"},
            "labeler": {"name": "oracle"},
            "output": {"picture": False},
        }
    )
    report = build_static_map(
        open_sequence(tmp_path / "sim"), settings, tmp_path / "out", progress=False
    )
    assert report["ego_crop"]["ego_cells"] > 0
    total = sum(len(s.points) for s in scans)
    assert sum(int(b.sum()) for b in body) <= report["ego_returns_cropped"] < 0.01 * total
    for k in (0, 9, 19):
        labels = read_label(tmp_path / "out" / "labels" / f"{k:06d}.label")
        assert len(labels) == len(scans[k].points) and (labels[body[k]] == 0).all()


@pytest.mark.parametrize("scene", NUSCENES_SCENES)
def test_nuscenes_ego_returns_are_all_cropped(scene):
    folder = require_nuscenes(scene)
    from staticmap.datasets import open_sequence

    view = cropped_view(open_sequence(folder), CropConfig())
    ego = other = lost = 0
    for k in range(0, len(view), 3):
        scan = view[k]
        classes = np.fromfile(folder / "lidarseg" / f"{k:06d}.lidarseg", np.uint8)
        kept = np.zeros(len(classes), bool) if scan.kept is None else scan.kept
        if scan.kept is None:
            kept[:] = True
        ego += int((kept & (classes == 31)).sum())
        other += int((classes != 31).sum())
        lost += int((~kept & (classes != 31)).sum())
    assert ego == 0 and lost < 1e-3 * other


def test_kitti360_keeps_all_but_its_few_self_returns():
    require_kitti360()
    from staticmap.datasets import open_sequence

    view = cropped_view(open_sequence(require_kitti360()), CropConfig())
    total = cropped = 0
    for k in range(0, len(view), 5):
        scan = view[k]
        total += scan.input_points
        cropped += scan.input_points - len(scan)
    assert cropped < 0.005 * total
