"""staticmap.scan: the scan record and the walk over a sequence in the world frame."""

import numpy as np


def test_world_scans_reads_every_step_th_scan_with_the_given_poses():
    from staticmap.scan import world_scans
    from staticmap.simulation import SimulationConfig, simulate

    sequence = simulate(SimulationConfig(frames=4, seed=3, sensor={"beams": 16, "columns": 256}))
    shifted = np.array(sequence.poses)
    shifted[:, 2, 3] += 10.0
    got = list(world_scans(sequence, shifted, step=2))
    assert [scan.index for scan, _ in got] == [0, 2]
    for scan, world in got:
        np.testing.assert_allclose(world, scan.world_points() + np.float32([0, 0, 10]), atol=1e-4)
