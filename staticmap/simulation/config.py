"""Settings of the synthetic LiDAR sequence generator."""

from __future__ import annotations

from pydantic import BaseModel, Field


class SensorConfig(BaseModel):
    beams: int = Field(64, description="64 (HDL-64E elevations), 32 (HDL-32E) or any count (even spread)")
    columns: int = Field(1024, ge=16, description="azimuth steps per revolution")
    max_range: float = Field(80.0, gt=1.0, description="metres; farther returns are dropped")
    min_range: float = Field(1.5, ge=0.0, description="metres; nearer returns are dropped")
    height: float = Field(1.73, description="sensor height above the ground, metres (KITTI: 1.73)")
    range_noise: float = Field(0.02, ge=0.0, description="Gaussian range noise sigma, metres")
    dropout: float = Field(0.01, ge=0.0, lt=1.0, description="fraction of returns lost at random")


class WorldConfig(BaseModel):
    block_width: float = Field(90.0, ge=40.0, description="x extent of the road loop, metres")
    block_height: float = Field(60.0, ge=40.0, description="y extent of the road loop, metres")
    corner_radius: float = Field(16.0, ge=8.0, le=20.0, description="turn radius of the loop, metres")
    relief: float = Field(1.0, ge=0.0, description="scale of the ground relief (slopes, bumps)")
    parked_cars: int = Field(30, ge=0)
    standing_people: int = Field(6, ge=0)


class TrafficConfig(BaseModel):
    moving_cars: int = Field(10, ge=0, description="cars in the other lanes, 1.5 to 15 m/s")
    pedestrians: int = Field(14, ge=0, description="walkers on the sidewalks, 0.8 to 1.7 m/s")
    cyclists: int = Field(4, ge=0, description="cyclists on the bike lanes, 3 to 7 m/s")
    stop_and_go: float = Field(0.3, ge=0.0, le=1.0, description="fraction of agents that stop and start")


class SimulationConfig(BaseModel):
    """A closed-loop urban drive with exact labels and poses. Deterministic for a seed."""

    frames: int = Field(100, ge=1)
    seed: int = 0
    rate_hz: float = Field(10.0, gt=0.0)
    speed: float = Field(8.0, gt=0.0, le=20.0, description="ego cruise speed, m/s")
    standstill: float = Field(0.5, ge=0.0, description="seconds at rest before driving off")
    sensor: SensorConfig = SensorConfig()
    world: WorldConfig = WorldConfig()
    traffic: TrafficConfig = TrafficConfig()
