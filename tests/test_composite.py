"""Composition (staticmap.simulation.composite): movers ray-cast into a real-like static background.

Every case of the issue, with exact geometry (no range noise, no dropout): a real point whose ray
an object blocks moves onto the object (moving), a ray without return that hits an object gets a
point, the points shadowed come back (static) once the object has passed, a standing copy is the
same in every scan and static, and a stopped mover is static while it stands.
"""

from __future__ import annotations

import numpy as np
import pytest
from composite_scene import COLUMNS, HEIGHT, StaticBackground, box_mover

from staticmap.errors import DataError
from staticmap.simulation.composite import CompositeConfig, CompositedSequence
from staticmap.simulation.composite_rays import missing_rays

EXACT = {
    "range_noise": 0.0,
    "dropout": 0.0,
    "movers": 0,
    "standing": 0,
    "beams": 16,
    "columns": COLUMNS,
}


def composited(movers, frames: int = 10) -> CompositedSequence:
    sequence = CompositedSequence(StaticBackground(frames), config=CompositeConfig(**EXACT))
    sequence.movers = movers
    return sequence


def blocked_by_box(
    points: np.ndarray, centre_x: float, face_y: float, half_length: float, top: float
) -> tuple[np.ndarray, np.ndarray]:
    """Which rays to ``points`` cross the box's face nearest the sensor (plane y = face_y, |x - centre_x|
    < half_length, ground to ``top`` above it), and the range there; the face edges are left out."""
    scale = face_y / np.where(np.abs(points[:, 1]) > 1e-9, points[:, 1], np.nan)
    at = points * scale[:, None]
    inside = (scale > 0) & (scale < 1) & (np.abs(at[:, 0] - centre_x) < half_length - 0.02)
    inside &= (at[:, 2] > -HEIGHT + 0.02) & (at[:, 2] < -HEIGHT + top - 0.02)
    return inside, np.linalg.norm(at, axis=1)


def test_blocked_points_move_onto_the_object_and_come_back_when_it_has_passed():
    # A 4 x 2 x 1.5 m box between sensor and wall (near face y = 5), driving along x at 15 m/s.
    sequence = composited([box_mover(1000, (0.0, 6.0), (15.0, 0.0))])
    real = sequence.background[0]
    first, last = sequence[0], sequence[9]
    blocked, face_range = blocked_by_box(real.points, 0.0, 5.0, 2.0, 1.5)
    assert blocked.sum() > 50
    # Every real ray is still there (no dropout): row i is real point i's ray.
    assert len(first.points) >= len(real.points)
    rows = np.arange(len(real.points))
    moved = (first.labels[rows] & 0xFFFF) == 259
    edges = (
        blocked_by_box(real.points, 0.0, 5.0, 2.04, 1.54)[0]
        & ~blocked_by_box(real.points, 0.0, 5.0, 1.96, 1.46)[0]
    )
    assert np.array_equal(moved[~edges], blocked[~edges])
    assert np.all(first.labels[rows][moved] >> 16 == 1000)
    np.testing.assert_allclose(
        np.linalg.norm(first.points[rows][blocked], axis=1), face_range[blocked], atol=1e-3
    )
    unmoved = ~moved
    np.testing.assert_array_equal(first.points[rows][unmoved], real.points[unmoved])
    assert np.all(first.labels[rows][unmoved] == 9)
    # At 0.9 s the box is at x = 13.5: the points it shadowed in scan 0 are back, real and static.
    np.testing.assert_array_equal(last.points[rows][blocked], real.points[blocked])
    assert np.all(last.labels[rows][blocked] == 9)


def test_rays_without_return_get_a_point_where_they_hit_an_object():
    # A 3 m tall box on the side without a wall (near face y = -5): rays above the horizon return
    # nothing there, except from the box.
    sequence = composited([box_mover(1001, (0.0, -6.0), (0.0, 0.0), height=3.0)], frames=2)
    real = sequence.background[0]
    missing = missing_rays(real.points, 16, COLUMNS)
    assert len(missing) and np.all(np.linalg.norm(missing, axis=1) > 0.99)
    scan = sequence[0]
    new = scan.points[len(real.points) :]
    assert len(new) > 20
    assert np.all(scan.labels[len(real.points) :] & 0xFFFF == 20)  # a standing box: at rest
    np.testing.assert_allclose(new[:, 1], -5.0, atol=1e-3)  # on the box's near face
    # Above the rays that meet the ground within the 60 m the background's sensor sees.
    assert np.all(np.abs(new[:, 0]) <= 2.0 + 1e-3) and np.all(new[:, 2] > -0.2)
    # Each new point lies on a ray the sensor sent that had returned nothing.
    directions = new / np.linalg.norm(new, axis=1, keepdims=True)
    assert np.max(directions @ missing.T, axis=1).min() > 1 - 1e-6


def test_a_standing_copy_is_identical_in_every_scan_and_static():
    sequence = composited([box_mover(1002, (3.0, 6.0), (0.0, 0.0))], frames=6)
    meshes = [sequence.mesh(i) for i in range(6)]
    for mesh in meshes[1:]:
        np.testing.assert_array_equal(mesh[0], meshes[0][0])
    labels = [sequence[i].labels for i in range(6)]
    on_box = labels[0] >> 16 == 1002
    assert on_box.sum() > 50
    assert np.all(labels[0][on_box] & 0xFFFF == 20)
    for other in labels[1:]:
        np.testing.assert_array_equal(other, labels[0])


def test_a_stopped_mover_is_static_while_it_stands():
    from staticmap.simulation import agents

    mover = box_mover(1003, (-4.0, 6.0), (10.0, 0.0))
    stop = int(0.45 / agents._DT)
    mover.distance[stop:] = mover.distance[stop]  # stands from 0.45 s on
    sequence = composited([mover])
    assert mover.semantic(0.2) == 259 and mover.semantic(0.7) == 20
    early, late = sequence[2].labels, sequence[8].labels
    assert np.all(early[early >> 16 == 1003] & 0xFFFF == 259)
    assert np.all(late[late >> 16 == 1003] & 0xFFFF == 20)


def test_drawn_objects_keep_clear_of_the_sensor_and_the_wall():
    sequence = CompositedSequence(
        StaticBackground(10), config=CompositeConfig(seed=3, movers=6, standing=3)
    )
    assert len(sequence.movers) >= 1
    for mover in sequence.movers:
        for t in sequence.timestamps:
            xy, _ = mover.pose(float(t))
            assert np.hypot(*xy) > 2.0  # never on the sensor
    scan = sequence[5]
    inserted = scan.labels >> 16 >= 1000
    assert np.all(scan.points[inserted, 1] < 12.0 + 0.1)  # nothing behind the wall's surface


def test_a_background_without_poses_is_a_clear_error():
    background = StaticBackground(3)
    background.poses = None
    with pytest.raises(DataError, match="static-background.*poses"):
        CompositedSequence(background)


def test_simulate_background_writes_a_labelled_sequence(tmp_path):
    from typer.testing import CliRunner

    from staticmap.cli.app import app
    from staticmap.datasets import open_sequence, write_semantic_kitti

    background = write_semantic_kitti(tmp_path / "bg", StaticBackground(4), progress=False)
    result = CliRunner().invoke(
        app,
        [
            "simulate",
            str(tmp_path / "out"),
            "--background",
            str(background),
            "--movers",
            "3",
            "--standing",
            "2",
            "--seed",
            "5",
        ],
    )
    assert result.exit_code == 0, result.output
    out = open_sequence(tmp_path / "out")
    assert len(out) == 4 and out.has_labels
    labels = np.concatenate([out[i].labels for i in range(4)])
    assert np.any(labels >> 16 >= 1000)  # objects were inserted
    assert (tmp_path / "out" / "composite.json").exists()


def test_uncovered_points_are_those_an_earlier_object_position_hid():
    from staticmap.simulation.composite_shadow import uncovered_mask

    sequence = composited([box_mover(1004, (0.0, 6.0), (15.0, 0.0))])
    real = sequence.background[0]
    scan = sequence[9]
    uncovered = uncovered_mask(sequence, scan.points, scan.labels, 9)
    rows = np.arange(len(real.points))
    # The box at 0.2 s (the window's oldest scan, 2) stood at x = 3: what it hid then is uncovered.
    hidden_at_2 = blocked_by_box(real.points, 3.0, 5.0, 1.98, 1.48)[0]
    assert hidden_at_2.sum() > 50
    assert np.all(uncovered[rows][hidden_at_2])
    assert not np.any(uncovered[rows][blocked_by_box(real.points, -20.0, 5.0, 2.0, 1.5)[0]])
    assert not np.any(
        uncovered[len(real.points) :]
    )  # points on the object itself are not background


@pytest.mark.slow
def test_background_a_mover_uncovers_is_not_flagged():
    """The issue's disocclusion check, on the real KITTI-360 frames with one car passing: at most 1 % of
    the background points it uncovered are flagged by the shipped weights (every window) as
    ``mambamos predict`` flags them (after the visibility gate; the network alone: 1.38 %), pooled
    over the cars of four seeds (one car's share depends on the car drawn)."""
    from composite_mos_check import pooled_disocclusion
    from real_data import require_kitti360

    from mambamos.checkpoint import load_model
    from mambamos.inference.visibility import VisibilityGate
    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    background = open_sequence(require_kitti360().parent)
    poses = estimate_poses(background, PosesConfig(detect_loops=False)).odometry.poses
    gate = VisibilityGate()
    result = pooled_disocclusion(load_model("default"), background, poses, gate=gate)
    assert result["uncovered"] > 2000, "the cars should uncover background in several scans"
    assert result["share"] <= 1.0, (
        f"{result['flagged']} of {result['uncovered']} uncovered points flagged"
    )
