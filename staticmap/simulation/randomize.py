"""``randomized_config(seed)``: one draw from a training distribution with no shortcut.

Everything that carries no motion information is drawn from the seed: the sensor (model,
columns, height, rate, noise, dropout, snapshot or raw sweep), the town (block size, relief,
hedges, glass, wires, clutter, static movables in every place), the traffic (density, generic
movers, crossings, cars pulling out; agents that stand still are labelled static) and the
returns real sensors give (porous vegetation, glass, thin structures, mixed pixels, self
returns). N seeds give N diverse sequences::

    configs = [randomized_config(seed, frames=150) for seed in range(100, 120)]
"""

from __future__ import annotations

import numpy as np

from staticmap.config import _merge
from staticmap.simulation.config import SimulationConfig

_MODELS = ("hdl-64e", "hdl-32e", "vlp-16", "os1-64", "os1-128")
_MODEL_WEIGHTS = (0.3, 0.2, 0.1, 0.2, 0.2)
_RANDOMIZE = 7919  # second word of the seed sequence: the draw is independent of the town's


def _sensor(rng: np.random.Generator) -> dict:
    model = str(rng.choice(_MODELS, p=_MODEL_WEIGHTS))
    # 2048 columns is KITTI's density; 128 beams keep to 1024 so a scan stays about a second.
    columns = int(rng.choice([512, 1024, 1024, 2048] if model != "os1-128" else [512, 1024]))
    return {
        "model": model,
        "columns": columns,
        "height": rng.uniform(1.4, 2.5),
        "max_range": rng.uniform(60.0, 120.0),
        "min_range": rng.uniform(0.8, 2.5),
        "range_noise": rng.uniform(0.005, 0.04),
        "dropout": rng.uniform(0.0, 0.15),
        "sweep": "raw" if rng.random() < 0.5 else "snapshot",
    }


def _world(rng: np.random.Generator) -> dict:
    count = lambda high: int(rng.integers(0, high + 1))  # noqa: E731
    return {
        "block_width": rng.uniform(60.0, 180.0),
        "block_height": rng.uniform(40.0, 120.0),
        "corner_radius": rng.uniform(8.0, 20.0),
        "relief": rng.uniform(0.3, 1.8),
        "parked_cars": count(50),
        "standing_people": count(15),
        "hedges": rng.uniform(0.0, 0.7),
        "glass_facades": rng.uniform(0.0, 0.5),
        "wires": count(12),
        "thin_poles": count(40),
        "clutter": count(80),
        "static_generic": count(25),
        "lane_parked_cars": count(8),
        "road_people": count(8),
    }


def _traffic(rng: np.random.Generator) -> dict:
    count = lambda high: int(rng.integers(0, high + 1))  # noqa: E731
    return {
        "moving_cars": count(20),
        "pedestrians": count(30),
        "cyclists": count(10),
        "stop_and_go": rng.uniform(0.0, 0.7),
        "generic_movers": count(15),
        "crossing_pedestrians": count(10),
        "pulling_out": count(5),
        "stopped_static": True,
    }


def _returns(rng: np.random.Generator) -> dict:
    return {
        "vegetation_porosity": rng.uniform(0.3, 0.9),
        "vegetation_interior": rng.uniform(0.3, 0.9),
        "glass_pass": rng.uniform(0.3, 0.9),
        "glass_behind": rng.uniform(0.2, 0.8),
        "thin_return": rng.uniform(0.1, 0.6),
        "mixed_pixels": rng.uniform(0.0, 0.5),
        "mixed_pixel_edge": rng.uniform(0.5, 2.0),
        "self_return_scans": rng.uniform(0.0, 0.6),
        "self_return_share": rng.uniform(0.005, 0.05),
    }


def randomized_config(seed: int, frames: int = 150, **overrides) -> SimulationConfig:
    """A config with every setting that carries no motion information drawn from ``seed``.

    ``overrides`` are SimulationConfig fields (nested sections as dicts) that replace the draw,
    e.g. ``randomized_config(3, sensor={"model": "os1-128"})``. Deterministic for a seed.
    """
    rng = np.random.default_rng([seed, _RANDOMIZE])
    values = {
        "frames": frames,
        "seed": seed,
        "rate_hz": rng.uniform(10.0, 20.0),
        "speed": rng.uniform(2.0, 15.0),
        "standstill": rng.uniform(0.0, 3.0),
        "sensor": _sensor(rng),
        "world": _world(rng),
        "traffic": _traffic(rng),
        "returns": _returns(rng),
    }
    values = _merge(values, overrides)
    if "beams" in overrides.get("sensor", {}) and "model" not in overrides["sensor"]:
        values["sensor"].pop("model")  # a beam count asked for replaces the drawn model
    return SimulationConfig.model_validate(values)
