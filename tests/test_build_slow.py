"""Must-show at a larger size (slow): the oracle labeler keeps every static point and no ghost."""

import pytest

from staticmap.build import build_static_map
from staticmap.build_config import BuildConfig
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.simulation import SimulationConfig, simulate


@pytest.mark.slow
def test_oracle_build_on_a_64_beam_drive_has_DA_100_and_SA_at_least_99_9(tmp_path):
    config = SimulationConfig(frames=80, seed=21, standstill=0.0)
    write_semantic_kitti(tmp_path / "sim", simulate(config), progress=False)
    settings = BuildConfig.model_validate({"labeler": {"name": "oracle"},
                                           "poses": {"source": "ground-truth"},
                                           "output": {"picture": False}})
    report = build_static_map(open_sequence(tmp_path / "sim"), settings, tmp_path / "map",
                              progress=False)
    assert report["ghosts_before"] > 1000
    assert report["DA"] == 100.0
    assert report["SA"] >= 99.9


@pytest.mark.slow
def test_mambamos_build_on_an_unseen_seed_removes_95_percent_of_the_ghosts(tmp_path):
    # Seed 43 is none of the default weights' training seeds (100-105); the poses are the
    # pipeline's own (KISS-ICP + pose graph), as for real data.
    config = SimulationConfig(frames=60, seed=43)
    write_semantic_kitti(tmp_path / "sim", simulate(config), progress=False)
    sequence = open_sequence(tmp_path / "sim")
    output = {"picture": False, "labels": False}
    raw = build_static_map(sequence, BuildConfig.model_validate({
        "labeler": {"name": "none"}, "integrator": {"use_free_space": False}, "output": output}),
        tmp_path / "raw", progress=False)
    clean = build_static_map(sequence, BuildConfig.model_validate({"output": output}),
                             tmp_path / "clean", progress=False)
    print(f"\nraw ghosts {raw['ghosts_after']:,}, mambamos ghosts {clean['ghosts_after']:,}; "
          f"SA {clean['SA']:.2f} DA {clean['DA']:.2f} AA {clean['AA']:.2f}")
    assert raw["ghosts_after"] == clean["ghosts_before"] > 10_000
    assert clean["DA"] >= 95 and clean["SA"] >= 99
    assert clean["ghosts_after"] <= 0.05 * raw["ghosts_after"]
