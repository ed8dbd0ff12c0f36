"""Settings of the synthetic LiDAR sequence generator.

Every field that adds realism beyond the original generator defaults to "off", so a default
config (and every seed) still produces the sequences it produced before; ``randomized_config``
(staticmap.simulation.randomize) switches them on with values drawn from a seed.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, Field, model_validator

from staticmap.simulation.config_returns import ReturnsConfig
from staticmap.simulation.sensors import MODEL_BEAMS, SensorModel
from staticmap.simulation.towns import TownConfig


class SensorConfig(BaseModel):
    model: Optional[SensorModel] = Field(
        None,
        description="named sensor (hdl-64e, hdl-32e, vlp-16, os1-64, os1-128): sets beams and "
        "its elevation table; None: the table is chosen by `beams`",
    )
    beams: int = Field(
        64,
        description="64 (HDL-64E elevations), 32 (HDL-32E), 16 (VLP-16) or any "
        "count (even spread 2 to -24.9 deg)",
    )
    columns: int = Field(1024, ge=16, description="azimuth steps per revolution")
    max_range: float = Field(80.0, gt=1.0, description="metres; farther returns are dropped")
    min_range: float = Field(1.5, ge=0.0, description="metres; nearer returns are dropped")
    height: float = Field(1.73, description="sensor height above the ground, metres (KITTI: 1.73)")
    range_noise: float = Field(0.02, ge=0.0, description="Gaussian range noise sigma, metres")
    dropout: float = Field(0.01, ge=0.0, lt=1.0, description="fraction of returns lost at random")
    sweep: Literal["snapshot", "raw"] = Field(
        "snapshot",
        description="snapshot: every ray cast from the pose at the frame time (a deskewed "
        "scan, no per-point times); raw: each column cast from the pose at its own time within the "
        "sweep that ends at the frame time, points in the sensor frame at that time (not deskewed, "
        "as a real unrectified sweep) and Scan.times set",
    )

    @model_validator(mode="after")
    def _beams_of_the_model(self) -> "SensorConfig":
        if self.model is not None:
            expected = MODEL_BEAMS[self.model]
            if "beams" in self.model_fields_set and self.beams != expected:
                raise ValueError(
                    f"sensor.model {self.model} has {expected} beams, not {self.beams}"
                )
            self.beams = expected
        return self


class WorldConfig(BaseModel):
    block_width: float = Field(90.0, ge=40.0, description="x extent of the road loop, metres")
    block_height: float = Field(60.0, ge=40.0, description="y extent of the road loop, metres")
    corner_radius: float = Field(
        16.0, ge=8.0, le=20.0, description="turn radius of the loop, metres"
    )
    relief: float = Field(1.0, ge=0.0, description="scale of the ground relief (slopes, bumps)")
    parked_cars: int = Field(30, ge=0, description="static cars (10) in the parking strips")
    standing_people: int = Field(6, ge=0, description="static people (30) on the sidewalks")
    hedges: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="share of the verge (both sides) lined with "
        "hedges: long porous boxes 1-2.5 m high, vegetation (70)",
    )
    glass_facades: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="share of buildings with glass facades (see returns.glass_pass)",
    )
    wires: int = Field(0, ge=0, description="overhead wires (52) spanning the street at 5-8 m")
    thin_poles: int = Field(
        0, ge=0, description="thin sign posts (80), 2.5-5 cm radius, on sidewalks"
    )
    clutter: int = Field(
        0,
        ge=0,
        description="static clutter on sidewalks and verges: convex blobs, "
        "bins, benches (99), bollards (80), parked bikes (11), low walls (52)",
    )
    static_generic: int = Field(
        0,
        ge=0,
        description="static generic shapes (other-vehicle, 20: boxes "
        "0.3-6 m, cylinders, convex blobs, fence segments) at curbs, on "
        "sidewalks and in the traffic lanes",
    )
    lane_parked_cars: int = Field(
        0,
        ge=0,
        description="static cars (10) standing in the traffic lanes "
        "(stopped traffic; never the ego lane)",
    )
    road_people: int = Field(
        0, ge=0, description="static people (30) standing in the road (never the ego lane)"
    )
    lane_barriers: int = Field(
        0,
        ge=0,
        description="runs of 6-40 m of jersey barriers, works fences, low walls (52, 51) or "
        "hedges (70) on the lane lines beside the ego lane, 1.5-2 m from the sensor's path",
    )


class TrafficConfig(BaseModel):
    moving_cars: int = Field(10, ge=0, description="cars in the other lanes, 1.5 to 15 m/s")
    pedestrians: int = Field(14, ge=0, description="walkers on the sidewalks, 0.8 to 1.7 m/s")
    cyclists: int = Field(4, ge=0, description="cyclists on the bike lanes, 3 to 7 m/s")
    stop_and_go: float = Field(
        0.3, ge=0.0, le=1.0, description="fraction of agents that stop and start"
    )
    generic_movers: int = Field(
        0,
        ge=0,
        description="moving generic shapes (moving-other-vehicle, 259: "
        "boxes 0.3-6 m, cylinders, convex blobs, fence segments) in the lanes, "
        "parking strips and on sidewalks",
    )
    crossing_pedestrians: int = Field(
        0,
        ge=0,
        description="people (254) who cross the road, to and fro "
        "with waits at the kerbs; a crossing that would meet the ego is "
        "drawn again (up to 30 times, else left out)",
    )
    pulling_out: int = Field(
        0, ge=0, description="cars (252) that stand at the curb and pull out into the outer lanes"
    )
    stopped_static: bool = Field(
        False,
        description="label an agent that stands still (below 0.1 m/s: "
        "1 cm between 10 Hz scans, under the range noise) "
        "with its static class (car 10, person 30, bicyclist 31, other-vehicle "
        "20): a car waiting at a light does not move. Off: the old labels (an "
        "agent is moving for the whole drive)",
    )


class HandheldConfig(BaseModel):
    """How a hand-held sensor turns: at a yaw rate between ``turn_rate`` (deg/s) that changes
    direction every ``turn_period`` seconds, tilted up to ``tilt`` degrees."""

    turn_rate: tuple[float, float] = Field((20.0, 90.0), description="yaw rate range, deg/s")
    turn_period: float = Field(3.0, gt=0.0, description="seconds between changes of direction")
    tilt: float = Field(8.0, ge=0.0, le=30.0, description="largest roll and pitch, degrees")


class SimulationConfig(BaseModel):
    """A closed-loop urban drive with exact labels and poses. Deterministic for a seed."""

    frames: int = Field(100, ge=1)
    seed: int = 0
    rate_hz: float = Field(10.0, gt=0.0, description="scan rate; raw sweeps last 1 / rate_hz")
    speed: float = Field(8.0, gt=0.0, le=20.0, description="ego cruise speed, m/s")
    standstill: float = Field(0.5, ge=0.0, description="seconds at rest before driving off")
    start_speed: float = Field(
        0.0,
        ge=0.0,
        le=20.0,
        description="ego speed at the first scan, m/s (a recording cut from a drive under "
        "way); over 0 the standstill is skipped",
    )
    carry: Literal["car", "handheld"] = Field(
        "car",
        description="car: the sensor on a car's roof; handheld: carried by a walker along the "
        "street at walking pace (`speed` is capped at 2 m/s), swept to and fro (handheld.*)",
    )
    handheld: HandheldConfig = HandheldConfig()
    sensor: SensorConfig = SensorConfig()
    world: WorldConfig = WorldConfig()
    town: TownConfig = TownConfig()
    traffic: TrafficConfig = TrafficConfig()
    returns: ReturnsConfig = ReturnsConfig()
