"""The MambaMOS network on the CPU: forward/backward on an 8-scan window, overfitting, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mambamos.data import collate, scans_to_current_frame, window_to_point
from mambamos.labels import mos_classes
from mambamos.model import MambaMOS
from mambamos.presets import preset

TINY = dict(
    enc_depths=(1, 1, 1, 1, 1),
    enc_channels=(8, 8, 16, 16, 16),
    dec_depths=(1, 1, 1, 1),
    dec_channels=(8, 8, 16, 16),
    d_state=4,
    mlp_ratio=2.0,
    drop_path=0.0,
    tcbe_dropout=0.0,
)


def random_window(seed=0, scans=8, points=600):
    """A street-like multi-scan cloud: ground, two walls, and a box that moves along x."""
    rng = np.random.default_rng(seed)
    clouds, labels = [], []
    for t in range(scans):
        ground = np.column_stack(
            [
                rng.uniform(-10, 10, points),
                rng.uniform(-4, 4, points),
                rng.normal(-1.7, 0.02, points),
            ]
        )
        wall = np.column_stack(
            [
                rng.uniform(-10, 10, points // 2),
                np.where(rng.random(points // 2) < 0.5, -5, 5),
                rng.uniform(-1.7, 1.5, points // 2),
            ]
        )
        car = np.column_stack(
            [
                rng.uniform(0, 4, points // 3) - 3 + 1.0 * t,
                rng.uniform(-1, 1, points // 3),
                rng.uniform(-1.7, -0.3, points // 3),
            ]
        )
        cloud = np.concatenate([ground, wall, car]).astype(np.float32)
        clouds.append(cloud)
        labels.append(
            np.concatenate([np.ones(len(ground) + len(wall)), np.full(len(car), 3)]).astype(
                np.int64
            )
        )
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
        batched = model(
            collate(
                [
                    window_to_point(clouds, grid_size=0.25)[0],
                    window_to_point(clouds[:4] * 2, grid_size=0.25)[0],
                ]
            )
        )
    assert torch.equal(first, second)
    assert batched.shape[0] > first.shape[0] and torch.isfinite(batched).all()


@pytest.mark.slow  # 14 s; learning is shown by default in test_adapt's tiny fine-tune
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
        logits = model(sample)
        loss = torch.nn.functional.cross_entropy(logits, target, ignore_index=0)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.3 * losses[0]
    # (BatchNorm running statistics, momentum 0.01, lag far behind after 40 steps, so the
    # predictions checked are the training-mode ones of the last step.)
    predicted = logits.argmax(1)
    moving = target == 3
    assert (predicted[moving] == 3).float().mean() > 0.8


def test_window_to_point_rejects_mismatched_intensity():
    with pytest.raises(ValueError, match="intensities"):
        window_to_point([np.zeros((5, 3), np.float32)], [np.zeros(4)], grid_size=0.1)


@pytest.mark.slow
def test_forward_backward_on_a_simulated_8_scan_window():
    simulation = pytest.importorskip("staticmap.simulation")
    config = simulation.SimulationConfig(
        frames=8, seed=0, sensor=simulation.SensorConfig(beams=32, columns=512)
    )
    sequence = simulation.simulate(config)
    scans = [sequence[i] for i in range(7, -1, -1)]  # the current scan first, then its predecessors
    clouds = scans_to_current_frame(scans)
    cpu = preset("cpu")
    point, inverse = window_to_point(clouds, [s.intensity for s in scans], grid_size=cpu.grid_size)
    assert inverse.shape[0] == sum(len(s) for s in scans)
    target = torch.zeros(len(point), dtype=torch.long)
    target[inverse] = torch.from_numpy(np.concatenate([mos_classes(s.labels) for s in scans]))
    assert (target == 3).any() and (target == 1).any()
    torch.manual_seed(0)
    model = MambaMOS(cpu).train()
    logits = model(point)
    assert logits.shape == (len(point), 4)
    loss = torch.nn.functional.cross_entropy(logits, target, ignore_index=0)
    loss.backward()
    assert torch.isfinite(loss)
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in model.parameters())


def test_mos_class_mapping():
    labels = np.array(
        [0, 1, 9, 40, 99, 10, 30, 250, 251, 252, 259, 260 + 0, (7 << 16) | 252], dtype=np.uint32
    )
    assert mos_classes(labels).tolist() == [0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 0, 3]
