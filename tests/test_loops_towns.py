"""The must-show checks of loop detection on the six town styles of benchmarks/bench_loops.py
(slow: 260-600 ray-cast scans each, 3-8 minutes per town on two loaded cores).

Every town: at least 95 % of the revisits found, no false closure used, smoothing no worse than
the odometry; with injected yaw drift the same, and the ATE cut by at least 80 % (with drift,
grid-2x2-tour and big-block-fast need the second round of ``staticmap.poses.loop_passes``: the first
map of a revisit is proposed from a prior 7-10 m and 7-12 deg off).
"""

from __future__ import annotations

import pytest
from bench_loops import TOWNS, run_town

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", list(TOWNS))
def test_every_revisit_is_found_without_false_closures(name):
    result = run_town(TOWNS[name][1], extra=40.0, drift=0.03, seed=0)
    clean, drift = result["clean"], result["drift"]
    for case in (clean, drift):
        assert case["revisits"] > 0
        assert case["recall"] >= 0.95, (name, case["missed"], case["counts"])
        assert case["false"] == 0, (name, case["counts"])
    assert clean["ate_after"] <= clean["ate_before"] + 1e-6
    assert drift["ate_after"] <= 0.2 * drift["ate_before"], (
        drift["ate_before"],
        drift["ate_after"],
    )
