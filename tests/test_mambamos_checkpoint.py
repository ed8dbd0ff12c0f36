"""State-dict compatibility with the official release, checkpoint loading and the CLI."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from mambamos.checkpoint import infer_config, load_model, save_checkpoint
from mambamos.cli import app
from mambamos.data import window_to_point
from mambamos.model import MambaMOS
from mambamos.presets import preset
from staticmap.errors import DataError

MANIFEST = Path(__file__).parent / "data" / "mambamos_state_dict_manifest.json"
SMALL = dict(
    enc_depths=(1, 2, 1, 1, 1),
    enc_channels=(8, 8, 16, 16, 24),
    dec_depths=(1, 1, 1, 2),
    dec_channels=(8, 8, 16, 16),
    d_state=4,
    mlp_ratio=2.0,
)


@pytest.fixture(scope="module")
def paper_model():
    return MambaMOS(preset("paper"))


def test_paper_state_dict_matches_the_official_manifest(paper_model):
    manifest = json.loads(MANIFEST.read_text())
    ours = [
        (name, list(t.shape), str(t.dtype).replace("torch.", ""))
        for name, t in paper_model.state_dict().items()
    ]
    assert len(ours) == manifest["num_entries"] == 689
    for index, (mine, theirs) in enumerate(zip(ours, manifest["entries"])):
        assert mine == (theirs[0], theirs[1], theirs[2]), f"entry {index}"
    assert (
        sum(p.numel() for p in paper_model.parameters())
        == manifest["total_parameters"]
        == 49_204_647
    )


def test_config_is_read_back_from_the_shapes(paper_model):
    assert infer_config(paper_model.state_dict()) == preset("paper")
    small = preset("cpu", **SMALL)
    assert infer_config(MambaMOS(small).state_dict(), base=small) == small


def test_summary_reports_the_paper_parameter_count():
    result = CliRunner().invoke(app, ["summary", "--preset", "paper"])
    assert result.exit_code == 0, result.output
    assert "49,204,647" in result.output
    assert "backbone.enc.enc3.block5" in result.output


def sample_point():
    rng = np.random.default_rng(0)
    clouds = [rng.uniform(-8, 8, (400, 3)).astype(np.float32) for _ in range(8)]
    intensity = [rng.random(400) for _ in clouds]
    return lambda: window_to_point(clouds, intensity, grid_size=0.3)[0]


def write_official(model: MambaMOS, path: Path) -> None:
    """Save like Pointcept under DDP: module. prefix, and a scheduler whose class lives in a
    module (``pointcept.utils.scheduler``) that does not exist where the file is loaded."""
    names = ["pointcept", "pointcept.utils", "pointcept.utils.scheduler"]
    modules = {name: types.ModuleType(name) for name in names}

    class OneCycleLR:
        def __init__(self):
            self.total_steps = 100
            self.anneal_func = self._annealing_cos  # a bound method, as torch < 2.4 kept

        def _annealing_cos(self, start, end, pct):
            return end

    OneCycleLR.__module__ = "pointcept.utils.scheduler"
    OneCycleLR.__qualname__ = "OneCycleLR"
    modules["pointcept.utils.scheduler"].OneCycleLR = OneCycleLR
    sys.modules.update(modules)
    try:
        scheduler = OneCycleLR()
        optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3)
        torch.save(
            {
                "epoch": 50,
                "state_dict": {f"module.{k}": v for k, v in model.state_dict().items()},
                "optimizer": optimizer.state_dict(),
                "scheduler": {"anneal_func": scheduler.anneal_func},
                "scaler": None,
                "best_metric_value": 0.823,
            },
            path,
        )
    finally:
        for name in names:
            del sys.modules[name]


def test_official_wrapping_loads_and_gives_the_same_outputs(tmp_path):
    torch.manual_seed(3)
    model = MambaMOS(preset("cpu", **SMALL))
    # train-mode steps so that BatchNorm running statistics differ from their initial values
    make = sample_point()
    model.train()
    model(make()).sum().backward()
    model.eval()
    path = tmp_path / "model_best.pth"
    write_official(model, path)
    with pytest.raises(ModuleNotFoundError, match="pointcept"):
        torch.load(path, map_location="cpu", weights_only=False)
    loaded = load_model(path, config=model.config)
    inferred = load_model(path)
    with torch.no_grad():
        expected = model(make())
        assert torch.equal(loaded(make()), expected)
        assert torch.equal(inferred(make()), expected)

    out = tmp_path / "converted.pt"
    result = CliRunner().invoke(app, ["convert", str(path), str(out)])
    assert result.exit_code == 0, result.output
    with torch.no_grad():
        assert torch.equal(load_model(out)(make()), expected)


def test_our_checkpoint_round_trip_and_errors(tmp_path):
    model = MambaMOS(preset("cpu", **SMALL)).eval()
    path = tmp_path / "ours.pt"
    save_checkpoint(model, path)
    assert load_model(path).config == model.config
    with pytest.raises(DataError, match="no such checkpoint"):
        load_model(tmp_path / "missing.pt")
    bad = tmp_path / "bad.pt"
    torch.save({"state_dict": {"module.something": torch.zeros(2)}}, bad)
    with pytest.raises(DataError, match="bad.pt"):
        load_model(bad)
