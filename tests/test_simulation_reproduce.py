"""The default config still produces the sequences it produced before domain randomization.

Fingerprints computed on main at 1eb08d2, before any of the new settings existed (frames=30,
so the agents' speed profiles cover the same duration). Labels must match bit for bit; point
and intensity sums to 1e-6 (they are float32 ray-casts, equal here, but keep a margin for
Embree builds that round differently).
"""

import hashlib

import numpy as np
import pytest

from staticmap.simulation import SimulationConfig, simulate

BEFORE = {
    "default_seed0": (
        SimulationConfig(frames=30, seed=0),
        {
            0: (62967, "c9ae6c4fceb9c446", 954054.0049511609, 12153.897037283052),
            7: (63048, "7659ad09a0411181", 955213.8771501717, 12145.334803682286),
            29: (63009, "fdc51666ced584db", 950235.9098804733, 12435.376571538916),
        },
        1154.3022633479325,
    ),
    "b32_seed3": (
        SimulationConfig(frames=30, seed=3, sensor={"beams": 32, "columns": 512}),
        {
            3: (15032, "f75444b06a225ca1", 253657.24392501492, 2827.9799125930294),
            20: (15012, "d88b727553afba01", 249505.19145061952, 2836.2412140015513),
        },
        1171.1039202186018,
    ),
}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_default_config_gives_the_old_sequence(name):
    config, frames, poses_sum = BEFORE[name]
    sequence = simulate(config)
    assert float(np.abs(sequence.poses).sum()) == pytest.approx(poses_sum, rel=1e-12)
    for index, (count, labels_sha, points_sum, intensity_sum) in frames.items():
        scan = sequence[index]
        assert len(scan.points) == count
        assert hashlib.sha256(scan.labels.tobytes()).hexdigest()[:16] == labels_sha
        assert float(np.abs(scan.points.astype(np.float64)).sum()) == pytest.approx(
            points_sum, rel=1e-6
        )
        assert float(scan.intensity.astype(np.float64).sum()) == pytest.approx(
            intensity_sum, rel=1e-6
        )
        assert scan.times is None  # snapshots carry no per-point times
