"""Sensor models and ``randomized_config``: N seeds give N different, valid sequences."""

import numpy as np
import pytest
from pydantic import ValidationError

from mambamos.labels import is_moving
from staticmap.simulation import SensorConfig, randomized_config, simulate
from staticmap.simulation.lidar import ray_directions
from staticmap.simulation.sensors import MODEL_BEAMS, beam_elevations


@pytest.mark.parametrize(
    "model,beams,top,bottom",
    [
        ("hdl-64e", 64, 2.0, -24.33),
        ("hdl-32e", 32, 10.67, -30.67),
        ("vlp-16", 16, 15.0, -15.0),
        ("os1-64", 64, 22.5, -22.5),
        ("os1-128", 128, 22.5, -22.5),
    ],
)
def test_sensor_model_sets_beams_and_elevations(model, beams, top, bottom):
    config = SensorConfig(model=model, columns=64)
    assert config.beams == beams
    directions = ray_directions(config, 0.0)
    elevation = np.rad2deg(np.arcsin(directions[:, 2]))
    assert len(directions) == beams * 64
    assert elevation.max() == pytest.approx(top, abs=1e-6) and elevation.min() == pytest.approx(
        bottom, abs=1e-6
    )


def test_beam_count_alone_keeps_the_old_tables():
    assert np.allclose(beam_elevations(64), beam_elevations(64, "hdl-64e"))
    assert np.allclose(np.rad2deg(beam_elevations(40)), np.linspace(2.0, -24.9, 40))
    with pytest.raises(ValidationError, match="os1-128 has 128 beams"):
        SensorConfig(model="os1-128", beams=64)
    with pytest.raises(ValidationError):
        SensorConfig(model="hdl-128")


def test_randomized_config_is_deterministic_and_diverse():
    assert randomized_config(5) == randomized_config(5)
    configs = [randomized_config(seed, frames=40) for seed in range(40)]
    assert all(c.frames == 40 and c.seed == s for s, c in enumerate(configs))
    assert {c.sensor.model for c in configs} == set(MODEL_BEAMS)
    assert {c.sensor.sweep for c in configs} == {"raw", "snapshot"}
    heights = [c.sensor.height for c in configs]
    rates = [c.rate_hz for c in configs]
    assert 1.4 <= min(heights) < 1.6 and 2.3 < max(heights) <= 2.5
    assert 10.0 <= min(rates) < 11.0 and 19.0 < max(rates) <= 20.0
    assert len({c.world.block_width for c in configs}) == 40
    assert all(c.traffic.stopped_static and c.returns.vegetation_porosity > 0 for c in configs)


def test_randomized_config_takes_overrides():
    config = randomized_config(
        3, sensor={"model": "os1-128", "columns": 256}, traffic={"moving_cars": 0}
    )
    assert (
        config.sensor.beams == 128
        and config.sensor.columns == 256
        and config.traffic.moving_cars == 0
    )
    assert randomized_config(3, sensor={"beams": 24}).sensor.model is None


@pytest.mark.parametrize("seed", [11, 12])  # a snapshot and a raw sweep
def test_randomized_sequence_simulates_deterministically(seed):
    # A small town and range keep the ground mesh (built once per sequence) quick.
    small = {
        "sensor": {"model": "hdl-32e", "columns": 512, "max_range": 40.0},
        "world": {"block_width": 70.0, "block_height": 50.0},
    }
    config = randomized_config(seed, frames=12, **small)
    scan = simulate(config)[11]
    assert len(scan.points) > 3000 and scan.labels.shape == (len(scan.points),)
    again = simulate(config)[11]
    assert np.array_equal(scan.points, again.points) and np.array_equal(scan.labels, again.labels)
    assert np.array_equal(scan.intensity, again.intensity)
    assert (scan.times is not None) == (config.sensor.sweep == "raw")
    assert is_moving(scan.labels).mean() < 0.5
