"""Synthetic LiDAR sequences with exact ground truth (labels and poses), written as SemanticKITTI."""

from staticmap.simulation.config import SensorConfig, SimulationConfig, TrafficConfig, WorldConfig
from staticmap.simulation.config_returns import ReturnsConfig
from staticmap.simulation.randomize import randomized_config
from staticmap.simulation.sequence import SimulatedSequence, simulate

__all__ = [
    "ReturnsConfig",
    "SensorConfig",
    "SimulatedSequence",
    "SimulationConfig",
    "TrafficConfig",
    "WorldConfig",
    "randomized_config",
    "simulate",
]
