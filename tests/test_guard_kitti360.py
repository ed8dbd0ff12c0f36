"""The persistence guard on real scans: 12 of the 30 KITTI-360 scans in shared/data, built with
the shipped MambaMOS weights. Without the guard the network removes about 40 % of this static
street; with it the map keeps what is hit in place from changing viewpoints.
(The full 30-scan figure is in docs/benchmarks.md.)"""

from pathlib import Path

import pytest

from staticmap.build import build_static_map
from staticmap.build_config import BuildConfig
from staticmap.datasets import open_sequence

DRIVE = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti360_drive"
FALLBACK = Path("/work/shared/data/kitti360_drive")


def drive() -> Path:
    for root in (DRIVE.resolve(), FALLBACK):
        if (root / "velodyne").is_dir() and any((root / "velodyne").glob("*.bin")):
            return root / "velodyne"
    pytest.skip("the real KITTI-360 scans (shared/data/kitti360_drive/velodyne/*.bin) are not "
                "on this machine")


def test_the_guard_keeps_the_static_street_of_real_scans(tmp_path):
    from mambamos.weights import shipped_names

    if "default" not in shipped_names():
        pytest.skip("mambamos/weights/default.pt is not shipped")
    config = BuildConfig.model_validate({"output": {"picture": False, "labels": False}})
    report = build_static_map(open_sequence(drive()), config, tmp_path / "map", frames="0:12",
                              progress=False)
    kept = report["static_points"] / report["raw_points"]
    print(f"\nKITTI-360 scans 0-11: kept {100 * kept:.2f} % of {report['raw_points']:,}; "
          f"guard kept "
          f"{report['guard_kept_against_mos']:,} against MOS; MOS removed "
          f"{report['removed_by_mos_only'] + report['removed_by_both']:,}")
    assert report["guard"] is True
    # MOS flags about a third of this static street: the guard keeps most of that
    assert report["guard_kept_against_mos"] > 3 * report["removed_by_mos_only"]
    assert kept >= KEPT_AT_LEAST


# Measured 2026-12-16 with the shipped default weights: 91.69 % on scans 0-11 (a short clip
# leaves more cells that are seen from one side only), 95.69 % on all 30 scans, 59.56 % without
# the guard (docs/benchmarks.md). The lead's target for all 30 is 97 %: not reached yet.
KEPT_AT_LEAST = 0.91
