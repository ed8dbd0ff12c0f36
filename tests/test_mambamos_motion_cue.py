"""The shipped weights label motion, not appearance (issue 10): windows where nothing can move,
a drive with no moving agent, and the real KITTI-360 drive."""

from __future__ import annotations

import numpy as np
import pytest
from real_data import require_kitti360

from mambamos.checkpoint import load_model
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_MOVING

# The issue-10 cue tests build and predict whole drives (about 90 s together): run with -m slow.
pytestmark = pytest.mark.slow


def moving_share(model, scans, poses=None) -> float:
    """Share of the current scan's points whose argmax is 'moving'."""
    probabilities = predict_window(model, scans, poses)[0]
    return float(np.mean(np.argmax(probabilities, axis=1) == MOS_MOVING))


@pytest.fixture(scope="module")
def model():
    return load_model("default")


@pytest.fixture(scope="module")
def unseen_drive():
    from staticmap.simulation import SimulationConfig, simulate

    # Seed 950 is never trained on; 64 beams, default traffic.
    return simulate(SimulationConfig(frames=24, seed=950))


@pytest.fixture(scope="module")
def kitti360():
    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    sequence = open_sequence(require_kitti360())
    poses = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False).odometry.poses
    return [sequence[i] for i in range(len(sequence))], poses


@pytest.mark.parametrize("frame", [12, 23])
def test_a_frozen_window_has_nothing_moving(model, unseen_drive, frame):
    scan = unseen_drive[frame]
    assert moving_share(model, [scan] * model.config.num_scans) <= 0.001


@pytest.mark.parametrize("frame", [12, 23])
def test_a_single_scan_has_almost_nothing_moving(model, unseen_drive, frame):
    assert moving_share(model, [unseen_drive[frame]]) <= 0.01


def test_a_drive_without_moving_agents_is_static(model):
    from staticmap.simulation import SimulationConfig, simulate

    parked = simulate(
        SimulationConfig(
            frames=20,
            seed=951,
            traffic={"moving_cars": 0, "pedestrians": 0, "cyclists": 0},
            world={"parked_cars": 50, "standing_people": 20},
        )
    )
    shares = [
        moving_share(model, [parked[max(k - i, 0)] for i in range(model.config.num_scans)])
        for k in range(7, 20, 3)
    ]
    assert np.mean(shares) <= 0.003, shares


def test_real_frozen_windows(model, kitti360):
    scans, poses = kitti360
    copies = model.config.num_scans
    for frame in (10, 25):
        assert moving_share(model, [scans[frame]] * copies, [poses[frame]] * copies) <= 0.001


def test_real_drive_flags_at_most_two_percent(model, kitti360):
    scans, poses = kitti360
    shares = []
    for frame in range(7, len(scans), 4):
        window = [max(frame - i, 0) for i in range(model.config.num_scans)]
        shares.append(moving_share(model, [scans[i] for i in window], [poses[i] for i in window]))
    assert np.mean(shares) <= 0.02, [round(100 * s, 2) for s in shares]


@pytest.fixture(scope="module")
def new_shapes():
    """Boxes, cylinders, convex blobs and fence segments (shapes no training sequence has) moving
    in the lanes and on the sidewalks, and the same shapes, cars and people standing in the lanes
    and at the curbs."""
    from staticmap.simulation import SimulationConfig, simulate

    return simulate(
        SimulationConfig(
            frames=60,
            seed=960,
            traffic={
                "moving_cars": 0,
                "pedestrians": 0,
                "cyclists": 0,
                "generic_movers": 40,
                "stopped_static": True,
            },
            world={"static_generic": 25, "lane_parked_cars": 8, "road_people": 8},
        )
    )


def _new_shape_counts(model, sequence) -> dict[str, int]:
    from mambamos.labels import MOVABLE_IDS, mos_classes, semantic

    counts = dict(moving_found=0, moving=0, standing_flagged=0, standing=0)
    for frame in range(24, len(sequence), 4):
        scans = [sequence[max(frame - i, 0)] for i in range(model.config.num_scans)]
        flagged = np.argmax(predict_window(model, scans)[0], axis=1) == MOS_MOVING
        moving = mos_classes(scans[0].labels) == 3
        standing = np.isin(semantic(scans[0].labels), MOVABLE_IDS)
        counts["moving_found"] += int((flagged & moving).sum())
        counts["moving"] += int(moving.sum())
        counts["standing_flagged"] += int((flagged & standing).sum())
        counts["standing"] += int(standing.sum())
    return counts


@pytest.fixture(scope="module")
def new_shape_counts(model, new_shapes):
    return _new_shape_counts(model, new_shapes)


def test_anything_can_move(new_shape_counts):
    counts = new_shape_counts
    assert counts["moving"] > 2000
    assert counts["moving_found"] / counts["moving"] >= 0.80, counts


def test_anything_can_stand(new_shape_counts):
    counts = new_shape_counts
    assert counts["standing"] > 2000
    assert counts["standing_flagged"] / counts["standing"] <= 0.01, counts


def test_real_build_keeps_the_static_structure(tmp_path):
    """`staticmap build` on the first 12 real scans keeps >= 97 % of the raw map (the full 30-scan
    figure is in docs/model_card.md)."""
    from staticmap import BuildConfig, build_static_map
    from staticmap.datasets import open_sequence

    sequence = open_sequence(require_kitti360())
    report = build_static_map(
        sequence, BuildConfig(), tmp_path / "map", frames="0:12", progress=False
    )
    assert report["static_points"] / report["raw_points"] >= 0.97, report
