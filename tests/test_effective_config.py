"""The config.yaml a build writes is the config it ran with: every derived setting is in it, and
a build rerun from it writes the same labels, maps and poses."""

import hashlib

import numpy as np
import pytest
import yaml
from mambamos_tiny import write_tiny_sequence

from staticmap.config import load_config
from staticmap.datasets import open_sequence
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    import torch

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    folder = tmp_path_factory.mktemp("effective")
    torch.manual_seed(0)
    save_checkpoint(MambaMOS(preset("cpu", num_scans=3)).eval(), folder / "w.pt")
    return write_tiny_sequence(folder / "seq", frames=8), folder / "w.pt"


def _outputs(out) -> dict[str, str]:
    """Hashes of what a user keeps (the PLY comments carry the run id: left out)."""
    hashes = {}
    for path in sorted(out.rglob("*")):
        if path.suffix in (".ply", ".label", ".txt") and path.is_file():
            data = b"".join(
                line
                for line in path.read_bytes().splitlines(keepends=True)
                if not line.startswith(b"comment run_id")
            )
            hashes[str(path.relative_to(out))] = hashlib.sha256(data).hexdigest()
    return hashes


@pytest.mark.slow
@pytest.mark.parametrize("labeler", ["mambamos", "oracle"])
def test_a_build_rerun_from_its_config_yaml_writes_the_same(tiny, tmp_path, labeler):
    sequence, weights = tiny
    config = BuildConfig.model_validate(
        {
            "labeler": {"name": labeler, "weights": str(weights), "window": 3, "stride": 2},
            "poses": {"source": "odometry"},
            "output": {"picture": False},
        }
    )
    first = build_static_map(open_sequence(sequence), config, tmp_path / "first", progress=False)
    written = tmp_path / "first" / "config.yaml"
    settings = yaml.safe_load(written.read_text())
    # The derived settings are in the file: d_p for estimated poses, the oracle's zero margin.
    assert settings["integrator"]["pose_error"] == config.integrator.estimated_pose_error
    if labeler == "oracle":
        assert settings["integrator"]["ground"]["mos_margin"] == 0.0
    assert first["free_space_pose_error"] == settings["integrator"]["pose_error"]
    again = build_static_map(
        open_sequence(sequence),
        load_config(BuildConfig, written),
        tmp_path / "again",
        progress=False,
    )
    first_outputs, again_outputs = _outputs(tmp_path / "first"), _outputs(tmp_path / "again")
    # KISS-ICP's poses can differ in the last bits from run to run on a loaded machine (its
    # parallel loops sum in the order the threads finish): poses are compared as numbers
    for name in ("poses.txt", "poses_tum.txt"):
        first_outputs.pop(name), again_outputs.pop(name)
        np.testing.assert_allclose(
            np.loadtxt(tmp_path / "first" / name), np.loadtxt(tmp_path / "again" / name), atol=1e-9
        )
    assert first_outputs == again_outputs
    assert len(first_outputs) > 8
    assert (tmp_path / "again" / "config.yaml").read_text() == written.read_text()
    assert again["free_space_pose_error"] == first["free_space_pose_error"]
