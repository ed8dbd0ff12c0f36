"""Synthetic LiDAR sequences with exact ground truth (labels and poses), written as SemanticKITTI."""

from staticmap.simulation.config import SensorConfig, SimulationConfig, TrafficConfig, WorldConfig
from staticmap.simulation.sequence import SimulatedSequence, simulate

__all__ = ["SensorConfig", "SimulatedSequence", "SimulationConfig", "TrafficConfig", "WorldConfig",
           "simulate"]
