"""The MambaMOS network on the CPU: forward/backward on an 8-scan window, overfitting, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mambamos.data import collate, window_to_point
from mambamos.model import MambaMOS
from mambamos.presets import preset


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Small tensors on a shared machine run fastest (and steadiest) on one thread."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


TINY = dict(enc_depths=(1, 1, 1, 1, 1), enc_channels=(8, 8, 16, 16, 16), dec_depths=(1, 1, 1, 1),
            dec_channels=(8, 8, 16, 16), d_state=4, mlp_ratio=2.0, drop_path=0.0, tcbe_dropout=0.0)


def random_window(seed=0, scans=8, points=600):
    """A street-like multi-scan cloud: ground, two walls, and a box that moves along x."""
    rng = np.random.default_rng(seed)
    clouds, labels = [], []
    for t in range(scans):
        ground = np.column_stack([rng.uniform(-10, 10, points), rng.uniform(-4, 4, points),
                                  rng.normal(-1.7, 0.02, points)])
        wall = np.column_stack([rng.uniform(-10, 10, points // 2), np.where(rng.random(points // 2) < 0.5, -5, 5),
                                rng.uniform(-1.7, 1.5, points // 2)])
        car = np.column_stack([rng.uniform(0, 4, points // 3) - 3 + 1.0 * t, rng.uniform(-1, 1, points // 3),
                               rng.uniform(-1.7, -0.3, points // 3)])
        cloud = np.concatenate([ground, wall, car]).astype(np.float32)
        clouds.append(cloud)
        labels.append(np.concatenate([np.ones(len(ground) + len(wall)), np.full(len(car), 3)]).astype(np.int64))
    return clouds, labels


def voxel_labels(labels, inverse, count):
    raw = torch.from_numpy(np.concatenate(labels))
    out = torch.zeros(count, dtype=torch.long)
    out[inverse] = raw
    return out


def test_cpu_preset_forward_backward_on_an_8_scan_window():
    clouds, _ = random_window()
    intensity = [np.random.default_rng(i).random(len(c)) for i, c in enumerate(clouds)]
    point, inverse = window_to_point(clouds, intensity, grid_size=0.2)
    assert inverse.shape[0] == sum(len(c) for c in clouds)
    assert set(point.tn.tolist()) == set(range(8))
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu")).train()
    logits = model(point)
    assert logits.shape == (len(point), 4) and torch.isfinite(logits).all()
    logits.logsumexp(dim=1).mean().backward()
    grads = [p.grad for p in model.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert model.backbone.enc.enc0.block0.cpe[0].weight.grad.abs().sum() > 0


def test_eval_is_deterministic_and_batches_run():
    clouds, _ = random_window(seed=1, points=300)
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu", **TINY)).eval()
    with torch.no_grad():
        first = model(window_to_point(clouds, grid_size=0.25)[0])
        second = model(window_to_point(clouds, grid_size=0.25)[0])
        batched = model(collate([window_to_point(clouds, grid_size=0.25)[0],
                                 window_to_point(clouds[:4] * 2, grid_size=0.25)[0]]))
    assert torch.equal(first, second)
    assert batched.shape[0] > first.shape[0] and torch.isfinite(batched).all()


def test_overfits_one_sample():
    clouds, labels = random_window(seed=2, points=300)
    point, inverse = window_to_point(clouds, grid_size=0.25)
    target = voxel_labels(labels, inverse, len(point))
    torch.manual_seed(0)
    model = MambaMOS(preset("cpu", **TINY)).train()
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(40):
        sample = window_to_point(clouds, grid_size=0.25)[0]
        loss = torch.nn.functional.cross_entropy(model(sample), target, ignore_index=0)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.3 * losses[0]
    model.eval()
    with torch.no_grad():
        predicted = model(window_to_point(clouds, grid_size=0.25)[0]).argmax(1)
    moving = target == 3
    assert (predicted[moving] == 3).float().mean() > 0.8


def test_window_to_point_rejects_mismatched_intensity():
    with pytest.raises(ValueError, match="intensities"):
        window_to_point([np.zeros((5, 3), np.float32)], [np.zeros(4)], grid_size=0.1)
