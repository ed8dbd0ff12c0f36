"""The visibility gate (mambamos.inference.visibility): flags stand where the rays show motion."""

from types import SimpleNamespace

import numpy as np
import pytest

from mambamos.inference.visibility import GateConfig, RangeImage, VisibilityGate, beam_spacing
from mambamos.labels import MOS_MOVING, MOS_STATIC

ELEVATIONS = np.radians(np.arange(-15.0, 15.1, 2.0))  # a VLP-16's beams
AZIMUTHS = np.radians(np.arange(-60.0, 60.0, 0.2))  # the half ahead is enough
WALL = ((20.0, -30.0, -1.8), (21.0, 30.0, 6.0))  # a wall 20 m ahead, the ground at -1.8 m


def cast(boxes, sensor=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Sensor-frame returns of rays from ``sensor`` (world x, y, z; no rotation) against
    axis-aligned boxes ((lower), (upper)): the nearest hit of each ray, none beyond 50 m."""
    elevation, azimuth = np.meshgrid(ELEVATIONS, AZIMUTHS, indexing="ij")
    direction = np.stack(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ],
        axis=-1,
    ).reshape(-1, 3)
    origin = np.asarray(sensor)
    nearest = np.full(len(direction), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for lower, upper in boxes:
            t1 = (np.asarray(lower) - origin) / direction
            t2 = (np.asarray(upper) - origin) / direction
            near = np.nanmax(np.minimum(t1, t2), axis=1)
            far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (far >= near) & (near > 0)
            nearest = np.where(hit & (near < nearest), near, nearest)
    keep = nearest < 50.0
    return direction[keep] * nearest[keep, None]


def scan(index: int, boxes, sensor=(0.0, 0.0, 0.0)):
    return SimpleNamespace(index=index, points=cast(boxes, sensor))


def pose(x: float = 0.0, y: float = 0.0) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:2, 3] = x, y
    return matrix


def flag_inside(points: np.ndarray, box) -> np.ndarray:
    """Probabilities (n, 4): moving for the points inside ``box`` (grown by 5 cm), else static."""
    lower, upper = np.asarray(box[0]) - 0.05, np.asarray(box[1]) + 0.05
    inside = np.all((points >= lower) & (points <= upper), axis=1)
    probs = np.zeros((len(points), 4))
    probs[:, MOS_STATIC] = 1.0
    probs[inside] = 0.0
    probs[inside, MOS_MOVING] = 1.0
    return probs


def gated_share(current, older, box, poses=(pose(), pose())) -> tuple[int, float]:
    """Flagged points inside ``box`` of the current scan, and the share the gate keeps."""
    probs = flag_inside(current.points, box)
    flagged = int((probs[:, MOS_MOVING] > 0.5).sum())
    gated = VisibilityGate().gate(probs, [current, *older], list(poses))
    return flagged, float((gated[:, MOS_MOVING] > 0.5).sum() / max(flagged, 1))


def car(x: float, y: float):
    return ((x, y - 1.0, -1.8), (x + 4.0, y + 1.0, -0.3))


def test_beam_spacing_is_read_from_the_scan():
    points = cast([WALL])
    assert np.degrees(beam_spacing(points)) == pytest.approx(2.0, abs=0.1)
    assert RangeImage(points).row_height == pytest.approx(np.radians(2.0), abs=0.002)


def test_a_car_that_crossed_keeps_its_flags():
    # where the car is now, the older scan's rays reached the wall
    current, older = scan(1, [WALL, car(10.0, 0.0)]), scan(0, [WALL, car(10.0, -6.0)])
    flagged, kept = gated_share(current, [older], car(10.0, 0.0))
    assert flagged > 50 and kept == 1.0


def test_a_car_that_stands_loses_its_flags():
    current, older = scan(1, [WALL, car(10.0, 0.0)]), scan(0, [WALL, car(10.0, 0.0)])
    flagged, kept = gated_share(current, [older], car(10.0, 0.0))
    assert flagged > 50 and kept == 0.0


def test_a_static_car_seen_from_a_moving_sensor_loses_its_flags():
    box = car(10.0, 4.0)
    current = scan(1, [WALL, box], sensor=(3.0, 0.0, 0.0))
    older = scan(0, [WALL, box])
    probs = flag_inside(current.points + [3.0, 0.0, 0.0], box)  # the box is in world coordinates
    gated = VisibilityGate().gate(probs, [current, older], [pose(3.0), pose()])
    assert (probs[:, MOS_MOVING] > 0.5).sum() > 50
    assert (gated[:, MOS_MOVING] > 0.5).sum() == 0


def test_the_wall_a_car_uncovers_loses_its_flags():
    # the older scan saw the car in front of the wall; now the wall behind it is flagged
    occluder = ((8.0, -2.0, -1.8), (12.0, 2.0, 0.5))
    current, older = scan(1, [WALL]), scan(0, [WALL, occluder])
    uncovered = ((19.9, -4.0, -1.8), (20.1, 4.0, 1.5))
    flagged, kept = gated_share(current, [older], uncovered)
    assert flagged > 20 and kept == 0.0


def test_a_car_driving_away_keeps_its_flags():
    # where it is now the older scan's rays hit the car itself (nearer); but the place where
    # it was (0.9 m nearer, within vacated_radius), this scan's rays now pass: vacated
    current, older = scan(1, [WALL, car(10.9, 0.0)]), scan(0, [WALL, car(10.0, 0.0)])
    flagged, kept = gated_share(current, [older], car(10.9, 0.0))
    assert flagged > 50 and kept == 1.0


def test_no_other_scan_or_nothing_flagged_leaves_the_probabilities():
    current = scan(0, [WALL, car(10.0, 0.0)])
    probs = flag_inside(current.points, car(10.0, 0.0))
    gate = VisibilityGate(GateConfig())
    assert gate.gate(probs, [current], [pose()]) is probs
    assert gate.gate(probs, [current, current], [pose(), pose()]) is probs  # a clamped window
    nothing = flag_inside(current.points, ((90.0, 0.0, 0.0), (91.0, 1.0, 1.0)))
    assert gate.gate(nothing, [current, scan(1, [WALL])], [pose(), pose()]) is nothing


def test_the_moving_mass_goes_to_static():
    current, older = scan(1, [WALL, car(10.0, 0.0)]), scan(0, [WALL, car(10.0, 0.0)])
    probs = flag_inside(current.points, car(10.0, 0.0)) * 0.5 + 0.125
    gated = VisibilityGate().gate(probs, [current, older], [pose(), pose()])
    np.testing.assert_allclose(gated.sum(axis=1), probs.sum(axis=1))
    assert (np.argmax(gated, axis=1) != MOS_MOVING).all()


def test_a_window_is_gated_scan_by_scan_and_vetoes_become_no_evidence():
    # the labeler's form: every scan of the window against the others; a standing car's flags
    # become 0.5 (no evidence) in both scans, a crossing car's stay
    standing, crossing = car(10.0, 8.0), (car(10.0, 0.0), car(10.0, -6.0))
    newer = scan(1, [WALL, standing, crossing[0]])
    older = scan(0, [WALL, standing, crossing[1]])
    moving = [
        np.maximum(flag_inside(s.points, standing), flag_inside(s.points, box))[:, MOS_MOVING]
        for s, box in ((newer, crossing[0]), (older, crossing[1]))
    ]
    gated = VisibilityGate().gate_window(moving, [newer, older], [pose(), pose()])
    for s, box, before, after in zip((newer, older), crossing, moving, gated):
        on_standing = flag_inside(s.points, standing)[:, MOS_MOVING] > 0.5
        on_crossing = flag_inside(s.points, box)[:, MOS_MOVING] > 0.5
        assert on_standing.sum() > 50 and on_crossing.sum() > 50
        assert (after[on_standing] == 0.5).all()
        np.testing.assert_array_equal(after[~on_standing], before[~on_standing])


def test_the_mambamos_labeler_gates_when_asked():
    from staticmap.labelers.config import LabelerConfig
    from staticmap.labelers.mambamos import MambaMOSLabeler

    assert MambaMOSLabeler(LabelerConfig(name="mambamos")).gate is None
    assert isinstance(
        MambaMOSLabeler(LabelerConfig(name="mambamos", gate=True)).gate, VisibilityGate
    )
