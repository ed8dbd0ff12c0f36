"""The simulated scans must be realistic enough for LiDAR odometry (issue 2)."""

import numpy as np
import pytest
from kiss_icp.config import load_config
from kiss_icp.kiss_icp import KissICP

from staticmap.simulation import simulate


@pytest.mark.slow  # a 120-scan drive (about 30 s); tests/test_odometry*.py check KISS-ICP fast
def test_kiss_icp_ends_within_one_percent_of_the_path_length():
    sequence = simulate(frames=120, seed=1)
    config = load_config(None)
    config.data.max_range, config.data.min_range, config.data.deskew = 80.0, 0.0, False
    config.mapping.voxel_size = 0.8
    odometry = KissICP(config)
    estimated = []
    for scan in sequence:
        odometry.register_frame(scan.points.astype(np.float64), np.array([]))
        estimated.append(odometry.last_pose.copy())
    truth = np.linalg.inv(sequence.poses[0]) @ sequence.poses
    path_length = np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1).sum()
    end_error = np.linalg.norm(estimated[-1][:3, 3] - truth[-1, :3, 3])
    assert path_length > 50.0  # the drive starts from standstill and covers real distance
    assert end_error < 0.01 * path_length, f"end error {end_error:.2f} m over {path_length:.1f} m"
