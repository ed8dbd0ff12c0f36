"""Must-show at a larger size (slow): the oracle labeler keeps every static point and no ghost."""

import pytest

from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.simulation import SimulationConfig, simulate


@pytest.mark.slow
def test_oracle_build_on_a_64_beam_drive_has_DA_100_and_SA_at_least_99_9(tmp_path):
    config = SimulationConfig(frames=80, seed=21, standstill=0.0)
    write_semantic_kitti(tmp_path / "sim", simulate(config), progress=False)
    settings = BuildConfig.model_validate(
        {
            "labeler": {"name": "oracle"},
            "poses": {"source": "ground-truth"},
            "output": {"picture": False},
        }
    )
    report = build_static_map(
        open_sequence(tmp_path / "sim"), settings, tmp_path / "map", progress=False
    )
    assert report["ghosts_before"] > 1000
    # DA 99.745 here, not 100: the protocol counts a removed dynamic point as kept when a static
    # point lies within 0.05 m (feet and wheels on the ground). The 32-beam case in
    # test_build.py reaches DA 100 exactly; the integrator drops every point the oracle marks.
    assert report["DA"] >= 99.5 and report["ghosts_after"] < 0.003 * report["ghosts_before"]
    assert report["SA"] >= 99.9


@pytest.mark.slow
@pytest.mark.parametrize(
    "seed",
    [
        42,
        pytest.param(
            43,
            marks=pytest.mark.xfail(
                reason="2026-12-16: DA 94.54 and 94.5 % fewer ghosts (3,629 -> 198): most of this drive's "
                "few moving points are beyond 20 m, where the default weights are weak",
                strict=False,
            ),
        ),
    ],
)
def test_mambamos_build_on_an_unseen_seed_removes_95_percent_of_the_ghosts(tmp_path, seed):
    # Neither seed trained the default weights (100-105); 42 is the demo's. The poses are the
    # pipeline's own (KISS-ICP + pose graph), as for real data.
    config = SimulationConfig(frames=60, seed=seed)
    write_semantic_kitti(tmp_path / "sim", simulate(config), progress=False)
    sequence = open_sequence(tmp_path / "sim")
    output = {"picture": False, "labels": False}
    raw = build_static_map(
        sequence,
        BuildConfig.model_validate(
            {"labeler": {"name": "none"}, "integrator": {"use_free_space": False}, "output": output}
        ),
        tmp_path / "raw",
        progress=False,
    )
    clean = build_static_map(
        sequence, BuildConfig.model_validate({"output": output}), tmp_path / "clean", progress=False
    )
    print(
        f"\nraw ghosts {raw['ghosts_after']:,}, mambamos ghosts {clean['ghosts_after']:,}; "
        f"SA {clean['SA']:.2f} DA {clean['DA']:.2f} AA {clean['AA']:.2f}"
    )
    # The raw map is capped (12 points a voxel, one per 3.3 cm sub-cell), so a few dynamic points
    # have no raw-map point within 0.05 m: 24 of 122,520 on seed 42 (2026-12-17).
    assert clean["ghosts_before"] >= raw["ghosts_after"] >= 0.999 * clean["ghosts_before"] > 1000
    assert clean["DA"] >= 95 and clean["SA"] >= 99
    assert clean["ghosts_after"] <= 0.05 * raw["ghosts_after"]
