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
