"""A hand-held sensor: carried along the street at walking pace and swept to and fro.

Hand-held scanners and low-rate keyframes of them turn far between scans: real hand-held
keyframes at 2 Hz turn 11 degrees on median and up to 43. Here the walker follows the ego lane
(the car's path at walking pace, without its springs) while the sensor yaws at a rate drawn
between ``turn_rate`` that changes direction every ``turn_period`` seconds, and rolls and
pitches slowly by up to ``tilt`` degrees.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation.config import HandheldConfig
from staticmap.simulation.ego import EgoMotion, rotation_rpy

WALKING_SPEED = 2.0  # m/s: the cap on a walker's `speed`


class HandheldMotion:
    """Sensor poses of a walker carrying the sensor: ``pose(t)`` like ``EgoMotion``'s."""

    def __init__(self, walk: EgoMotion, rng: np.random.Generator, config: HandheldConfig):
        self.walk, self.config = walk, config
        self.arc, self.speed = walk.arc, walk.speed  # where the walker is: the path's own
        periods = int(walk.arc.size * 0.01 / config.turn_period) + 2
        low, high = np.radians(config.turn_rate)
        # one yaw rate per period, alternating in sign: to and fro, never a standstill turn
        rates = rng.uniform(low, high, periods) * np.where(np.arange(periods) % 2, -1.0, 1.0)
        self._rates = rates
        self._yaw_at_start = np.r_[0.0, np.cumsum(rates * config.turn_period)]
        self._phase = rng.uniform(0, 2 * np.pi, 2)

    def yaw_offset(self, t: float) -> float:
        """Radians the sensor is turned from the walking direction at time ``t``."""
        period = int(t // self.config.turn_period)
        within = t - period * self.config.turn_period
        return float(self._yaw_at_start[period] + self._rates[period] * within)

    def pose(self, t: float) -> np.ndarray:
        """Sensor pose (4x4, sensor to world) at time ``t``."""
        base = self.walk.pose(t)
        tilt = np.radians(self.config.tilt)
        roll = tilt * np.sin(2 * np.pi * 0.23 * t + self._phase[0])
        pitch = tilt * np.sin(2 * np.pi * 0.17 * t + self._phase[1])
        pose = base.copy()
        # the walking direction's yaw from the path, the carried turn and tilts on top
        heading = np.arctan2(base[1, 0], base[0, 0])
        pose[:3, :3] = rotation_rpy(roll, pitch, heading + self.yaw_offset(t))
        return pose
