"""The ego car: a drive round the loop from standstill, with pitch, roll and heave.

The body follows the ground under its wheels (slopes, bumps, curbs), squats when it speeds up,
dives when it brakes, leans out in turns and rocks a little on its springs.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.terrain import Terrain

_DT = 0.01
WHEELBASE, TRACK = 2.7, 1.6


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


class EgoMotion:
    """Arc length, speed and acceleration of the ego over time, and its sensor poses."""

    def __init__(
        self,
        loop: RoadLoop,
        terrain: Terrain,
        rng: np.random.Generator,
        cruise: float,
        standstill: float,
        duration: float,
        sensor_height: float,
        start_speed: float = 0.0,
    ):
        self.loop, self.terrain, self.sensor_height = loop, terrain, sensor_height
        # Speed limit along the loop, propagated backwards so the car brakes before turns.
        grid = np.arange(0, 2 * loop.length, 0.5)
        limit = np.minimum(cruise, loop.curvature_speed_limit(grid))
        for i in range(len(grid) - 2, -1, -1):
            limit[i] = min(limit[i], np.sqrt(limit[i + 1] ** 2 + 2 * 1.5 * 0.5))
        limit = limit[: len(grid) // 2]
        steps = int(duration / _DT) + 2
        arc, speed, accel = np.zeros(steps), np.zeros(steps), np.zeros(steps)
        s, v = 0.0, float(start_speed)
        standstill = 0.0 if start_speed > 0 else standstill  # a drive under way does not wait
        for i in range(steps):
            t = i * _DT
            target = (
                0.0 if t < standstill else limit[int(np.mod(s, loop.length) / 0.5) % len(limit)]
            )
            a = float(np.clip((target - v) / 0.5, -2.5, 1.5))
            v = max(v + a * _DT, 0.0)
            s += v * _DT
            arc[i], speed[i], accel[i] = s, v, a
        # The body answers acceleration through its springs: a first-order lag of 0.3 s.
        body = np.zeros(steps)
        for i in range(1, steps):
            body[i] = body[i - 1] + (accel[i] - body[i - 1]) * _DT / 0.3
        self.arc, self.speed, self.accel = arc, speed, body
        self.wobble = rng.uniform(0, 2 * np.pi, size=4)

    def _sample(self, values: np.ndarray, t: float) -> float:
        return float(values[min(int(round(t / _DT)), len(values) - 1)])

    def pose(self, t: float) -> np.ndarray:
        """Sensor pose (4x4, sensor to world) at time ``t``."""
        s, v, a = (
            self._sample(self.arc, t),
            self._sample(self.speed, t),
            self._sample(self.accel, t),
        )
        xy, tangent = self.loop.frame(s, cross.EGO_LANE)
        normal = np.array([-tangent[1], tangent[0]])
        # Body oscillations grow with speed: a car waiting at rest does not rock.
        rocking = min(v / 5.0, 1.0)
        yaw = np.arctan2(tangent[1], tangent[0]) + rocking * 0.002 * np.sin(
            2.1 * t + self.wobble[0]
        )
        h = self.terrain.height
        front, back = h(xy + tangent * WHEELBASE / 2)[0], h(xy - tangent * WHEELBASE / 2)[0]
        left, right = h(xy + normal * TRACK / 2)[0], h(xy - normal * TRACK / 2)[0]
        ground = (front + back + left + right) / 4
        # Left turns (positive yaw rate) push the body outwards: right side down is +roll.
        yaw_rate = v / self._turn_radius(s)
        pitch = (
            -np.arctan((front - back) / WHEELBASE) - 0.0015 * a
        )  # squat and dive, ~0.09 deg per m/s^2
        pitch += rocking * 0.0025 * np.sin(2 * np.pi * 1.3 * t + self.wobble[1])
        roll = np.arctan((left - right) / TRACK) + 0.006 * v * yaw_rate
        roll += rocking * 0.0017 * np.sin(2 * np.pi * 1.1 * t + self.wobble[2])
        heave = rocking * 0.015 * np.sin(2 * np.pi * 1.7 * t + self.wobble[3])
        pose = np.eye(4)
        pose[:3, :3] = rotation_rpy(roll, pitch, yaw)
        pose[:3, 3] = [xy[0], xy[1], ground + self.sensor_height + heave]
        return pose

    def _turn_radius(self, s: float) -> float:
        return np.inf if self.loop.is_straight(s) else self.loop.corner_radius - cross.EGO_LANE
