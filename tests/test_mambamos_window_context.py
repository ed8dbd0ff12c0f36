"""The window context (mambamos.blocks.window_context): each sample's scan presence reaches the
network, it is zero-initialised, and weights trained without it load and predict exactly as before."""

from __future__ import annotations

import numpy as np
import torch
from mambamos_tiny import TINY_MODEL

from mambamos.blocks.window_context import scan_presence
from mambamos.checkpoint import (
    HEAD_CONTEXT_KEY,
    WINDOW_CONTEXT_KEY,
    infer_config,
    load_model,
    save_checkpoint,
)
from mambamos.data import collate, window_to_point
from mambamos.model import MambaMOS
from mambamos.presets import ModelConfig, preset


def window(seed: int = 0, scans: int = 3, points: int = 300) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-6, 6, (points, 3)).astype(np.float32) for _ in range(scans)]


def test_scan_presence_marks_the_scans_each_sample_holds():
    tn = torch.tensor([0, 0, 2, 0, 1, 5])
    batch = torch.tensor([0, 0, 0, 1, 1, 1])
    presence = scan_presence(tn, batch, num_scans=3)
    assert presence.tolist() == [[1, 0, 1], [1, 1, 1]]  # scan 5 counts as the oldest slot


def test_presets_and_official_layout():
    assert preset("cpu").window_context and not preset("paper").window_context
    assert not ModelConfig.from_dict({"num_scans": 8}).window_context  # configs saved before it
    without = MambaMOS(
        preset("cpu", **TINY_MODEL, window_context=False, head_context=False)
    ).state_dict()
    assert not any("window_context" in key for key in without)
    assert not ModelConfig.from_dict({"num_scans": 8}).head_context
    with_context = MambaMOS(preset("cpu", **TINY_MODEL)).state_dict()
    assert with_context[WINDOW_CONTEXT_KEY].shape == (
        TINY_MODEL["enc_channels"][0],
        TINY_MODEL["num_scans"],
    )
    assert torch.count_nonzero(with_context[WINDOW_CONTEXT_KEY]) == 0
    assert with_context[HEAD_CONTEXT_KEY].shape == (4, TINY_MODEL["num_scans"])
    assert torch.count_nonzero(with_context[HEAD_CONTEXT_KEY]) == 0
    base = preset("cpu", **TINY_MODEL)
    assert infer_config(without, base=base) == preset(
        "cpu", **TINY_MODEL, window_context=False, head_context=False
    )
    assert infer_config(with_context, base=base) == base


def test_weights_without_it_load_with_it_and_predict_bit_identically(tmp_path):
    torch.manual_seed(0)
    old = MambaMOS(preset("cpu", **TINY_MODEL, window_context=False, head_context=False)).eval()
    save_checkpoint(old, tmp_path / "old.pt")
    plain = load_model(tmp_path / "old.pt")
    extended = load_model(tmp_path / "old.pt", preset("cpu", **TINY_MODEL))
    assert hasattr(extended.backbone.embedding, "window_context")
    assert not hasattr(plain.backbone.embedding, "window_context")
    assert hasattr(extended, "head_window_context") and not hasattr(plain, "head_window_context")
    clouds = window()
    for sample in (clouds, clouds[:1]):  # a full and a lone window
        point = window_to_point(sample, grid_size=0.5, num_scans=3)[0]
        with torch.no_grad():
            assert torch.equal(plain(point), extended(point))


def test_shipped_default_weights_are_unchanged_with_a_zero_context():
    shipped = load_model("default")
    extended = load_model(
        "default",
        ModelConfig.from_dict(
            {**shipped.config.as_dict(), "window_context": True, "head_context": True}
        ),
    )
    point = window_to_point(window(scans=8, points=200), grid_size=0.25, num_scans=8)[0]
    with torch.no_grad():
        assert torch.equal(shipped(point), extended(point))


def test_the_network_can_tell_a_lone_scan_from_a_full_window():
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu", **TINY_MODEL)).eval()
    clouds = window()
    full = window_to_point(clouds, grid_size=0.5, num_scans=3)[0]
    lone = window_to_point(clouds[:1], grid_size=0.5, num_scans=3)[0]
    batch = collate([full, lone])
    model.train()
    model(batch).logsumexp(dim=1).mean().backward()
    assert model.backbone.embedding.window_context.weight.grad.abs().sum() > 0
    with torch.no_grad():
        context = model.backbone.embedding.window_context
        context.weight.copy_(torch.randn_like(context.weight))
        offsets = context(batch.tn, batch.batch)
    # Once learned, every point of the lone sample gets another offset than the full window's.
    assert not torch.allclose(offsets[batch.batch == 0][0], offsets[batch.batch == 1][0])
    assert torch.equal(
        offsets[batch.batch == 1],
        offsets[batch.batch == 1][:1].expand_as(offsets[batch.batch == 1]),
    )


def test_the_head_context_offsets_the_logits_of_a_lone_scan_only_once_learned():
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu", **TINY_MODEL)).eval()
    clouds = window()
    lone = window_to_point(clouds[:1], grid_size=0.5, num_scans=3)[0]
    full = window_to_point(clouds, grid_size=0.5, num_scans=3)[0]
    with torch.no_grad():
        before_lone, before_full = model(lone), model(full)
        model.head_window_context.weight[:, 0] = torch.tensor(
            [0.0, 0.0, 0.0, -5.0]
        )  # a lone-scan prior
        model.head_window_context.weight[:, 1:] = torch.tensor([0.0, 0.0, 0.0, 2.5])[:, None]
        after_lone, after_full = model(lone), model(full)
    # A lone window (only scan 0 present) gets -5 on the moving logit; a full one -5 + 2 x 2.5 = 0.
    assert torch.allclose(
        after_lone - before_lone, torch.tensor([0.0, 0.0, 0.0, -5.0]).expand_as(before_lone)
    )
    assert torch.allclose(after_full, before_full, atol=1e-5)


def test_an_absence_head_context_leaves_full_windows_exactly_as_they_are():
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu", **TINY_MODEL, head_context_absence=True)).eval()
    clouds = window()
    lone = window_to_point(clouds[:1], grid_size=0.5, num_scans=3)[0]
    full = window_to_point(clouds, grid_size=0.5, num_scans=3)[0]
    with torch.no_grad():
        before_lone, before_full = model(lone), model(full)
        model.head_window_context.weight.copy_(torch.randn_like(model.head_window_context.weight))
        after_lone, after_full = model(lone), model(full)
    assert torch.equal(after_full, before_full)  # no scan missing: exact zeros, whatever the weight
    missing = model.head_window_context.weight[:, 1:].sum(dim=1)  # scans 1 and 2 absent
    assert torch.allclose(after_lone - before_lone, missing.expand_as(before_lone), atol=1e-5)


def test_a_head_context_of_the_other_form_is_converted_exactly(tmp_path):
    torch.manual_seed(0)
    presence = MambaMOS(preset("cpu", **TINY_MODEL)).eval()
    with torch.no_grad():
        presence.head_window_context.weight.copy_(
            torch.randn_like(presence.head_window_context.weight)
        )
    save_checkpoint(presence, tmp_path / "presence.pt")
    absence = load_model(
        tmp_path / "presence.pt", preset("cpu", **TINY_MODEL, head_context_absence=True)
    )
    assert absence.head_window_context.absence
    save_checkpoint(absence, tmp_path / "absence.pt")
    back = load_model(tmp_path / "absence.pt", preset("cpu", **TINY_MODEL))
    clouds = window()
    for sample in (clouds, clouds[:1], clouds[:2]):  # full, lone and short windows: the same logits
        point = window_to_point(sample, grid_size=0.5, num_scans=3)[0]
        with torch.no_grad():
            assert torch.allclose(absence(point), presence(point), atol=1e-5)
            assert torch.allclose(back(point), presence(point), atol=1e-5)
    assert torch.allclose(back.head_window_context.weight, presence.head_window_context.weight)
