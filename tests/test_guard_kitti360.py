"""The persistence guard on real scans: 12 of the 30 KITTI-360 scans in shared/data, built with
the first shipped weights (``v1``), which flag about 40 % of this static street as moving. The map
keeps what is hit in place from changing viewpoints. (The full 30-scan figures are in
docs/history/benchmarks_2026-12.md; the build with today's default weights is
tests/test_mambamos_motion_cue.py.)"""

from pathlib import Path

import pytest
from real_data import require_kitti360

from staticmap.datasets import open_sequence
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_the_guard_keeps_the_static_street_of_real_scans(tmp_path):
    v1 = Path(__file__).resolve().parents[1] / "weights" / "v1.pt"  # not package data
    config = BuildConfig.model_validate(
        {"output": {"picture": False, "labels": False}, "labeler": {"weights": str(v1)}}
    )
    report = build_static_map(
        open_sequence(require_kitti360()), config, tmp_path / "map", frames="0:12", progress=False
    )
    kept = report["static_points"] / report["raw_points"]
    assert report["guard"] is True
    # v1 flags about a third of this static street: the guard keeps most of that. The counts are
    # points of the raw map, which the per-voxel cap thins where the street is dense (near the
    # sensor, hit in place: what the guard keeps) and not where it is sparse; the decisions per
    # voxel do not depend on the cap. Measured 2026-12-17 on scans 0-11: cap 12 with 3 sub-cells
    # a side (the default) 169,671 kept against MOS, 94,424 removed by MOS only, 88.68 % kept;
    # with the former cap of 60 points a voxel 359,916, 107,011 and 92.04 % (91.69 % on
    # 2026-12-16; 95.69 % on all 30 scans, 59.56 % without the guard:
    # docs/history/benchmarks_2026-12.md).
    assert report["guard_kept_against_mos"] > 1.5 * report["removed_by_mos_only"]
    assert kept >= 0.87
