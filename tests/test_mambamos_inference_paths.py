"""The inference-only CPU paths (compiled scan and convolution, the kept-points-only window
features) compute what the training paths compute."""

from __future__ import annotations

import numpy as np
import torch
from test_mambamos_model import random_window

from mambamos.data import window_to_point
from mambamos.model import MambaMOS
from mambamos.ops.grid import grid_sample
from mambamos.presets import preset


def old_window_features(points, intensities, grid_size, generator):
    """window_to_point's former feature code: [x, y, z, intensity, tn] for every raw point,
    then the kept rows."""
    feats = [
        np.column_stack([p, i, np.full(len(p), k, np.float32)])
        for k, (p, i) in enumerate(zip(points, intensities))
    ]
    coord = torch.from_numpy(np.concatenate(points))
    feat = torch.from_numpy(np.concatenate(feats).astype(np.float32))
    index = grid_sample(coord, grid_size, mode="random", generator=generator).index
    return coord[index], feat[index], feat[index, 4].long()


def test_window_features_are_the_former_ones_exactly():
    clouds, _ = random_window(seed=4)
    intensity = [
        np.random.default_rng(i).random(len(c)).astype(np.float32) for i, c in enumerate(clouds)
    ]
    point, _ = window_to_point(
        clouds, intensity, grid_size=0.2, mode="random", generator=torch.Generator().manual_seed(5)
    )
    coord, feat, tn = old_window_features(clouds, intensity, 0.2, torch.Generator().manual_seed(5))
    assert torch.equal(point.coord, coord)
    assert torch.equal(point.feat, feat) and point.feat.dtype == torch.float32
    assert torch.equal(point.tn, tn) and point.tn.dtype == torch.long


def test_inference_logits_equal_the_training_paths_logits():
    # Eval mode with autograd on runs the chunked scan and the per-offset torch convolutions;
    # inference mode the compiled ones. Same network, float rounding apart.
    clouds, _ = random_window(seed=2, points=500)
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu")).eval()
    point, _ = window_to_point(clouds, grid_size=0.25)
    reference = model(point)
    assert reference.requires_grad
    with torch.inference_mode():
        fast = model(point)
    assert torch.allclose(fast, reference.detach(), atol=1e-4, rtol=1e-4)
    assert (fast.argmax(1) == reference.argmax(1)).float().mean() > 0.999


def test_compiled_packing_positions_and_scan_groups_are_the_sorted_ones():
    from mambamos.ops.packing import packing

    group = torch.randint(0, 9, (5000,), generator=torch.Generator().manual_seed(0))
    group[group == 4] = 5  # an empty group in the middle
    pack = packing(group)
    # the torch form: stable argsort, position = rank - group start
    counts = torch.bincount(group, minlength=9)
    order = torch.argsort(group, stable=True)
    position = torch.empty_like(group)
    position[order] = torch.arange(group.numel()) - (torch.cumsum(counts, 0) - counts)[group[order]]
    assert (
        torch.equal(pack.position, position)
        and pack.length == int(counts.max())
        and pack.groups == 9
    )
    # MSSM's per-scan group ids: unique's inverse
    bt = group * 3 + 2
    _, inverse = torch.unique(bt, return_inverse=True)
    assert torch.equal((torch.cumsum(torch.bincount(bt) > 0, 0) - 1).index_select(0, bt), inverse)
