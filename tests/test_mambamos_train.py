"""Samples, augmentations, losses, optimizer groups, and a tiny resumable training run."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from mambamos_tiny import TINY_MODEL, tiny_scans, write_tiny_sequence

from mambamos.checkpoint import load_model
from mambamos.data import window_frames
from mambamos.model import MambaMOS
from mambamos.presets import preset
from mambamos.training.augment import (
    augment_points,
    random_flip,
    random_jitter,
    random_rotate_z,
    sphere_crop,
)
from mambamos.training.dataset import MultiScanDataset, build_sample, collate_samples
from mambamos.training.losses import lovasz_softmax, mos_loss
from mambamos.training.train import TrainSettings, make_optimizer, run_training
from staticmap.errors import DataError


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    return write_tiny_sequence(tmp_path_factory.mktemp("train") / "seq", frames=4)


def test_window_frames_clamp_at_start():
    assert window_frames(5, 3) == [5, 4, 3]
    assert window_frames(1, 4) == [1, 0, 0, 0]


def test_samples_are_in_the_current_frame_with_scan_index(sequence):
    dataset = MultiScanDataset([sequence], num_scans=3, grid_size=0.01, augment=False)
    sample = dataset[2]
    scans = tiny_scans(4)
    # Without augmentation every kept point is a raw point of scan k-tn moved into frame k = 2.
    tn = sample.point.tn.numpy()
    assert set(np.unique(tn)) == {0, 1, 2}
    assert np.array_equal(sample.point.feat[:, 4].numpy(), tn.astype(np.float32))
    shift = np.array([0.5 * 2, 0.0, 0.0])
    for t in range(3):
        world = scans[2 - t].points + np.array([0.5 * (2 - t), 0, 0])
        in_current = world - shift
        kept = sample.point.coord.numpy()[tn == t]
        distance = np.min(np.linalg.norm(kept[:, None, :3] - in_current[None], axis=2), axis=1)
        assert distance.max() < 1e-4
    # Labels: 40 -> static, 252 -> moving, 10 -> movable, 0 stays ignored.
    assert set(np.unique(sample.target.numpy())) <= {0, 1, 2, 3}
    assert (sample.target == 3).sum() > 0 and (sample.target == 2).sum() > 0


def test_dataset_needs_labels_and_poses(tmp_path):
    from staticmap.datasets import write_semantic_kitti

    scans = tiny_scans(2)
    for scan in scans:
        scan.labels = None
    folder = write_semantic_kitti(tmp_path / "nolabels", scans, progress=False)
    with pytest.raises(DataError, match="labels"):
        MultiScanDataset([folder])


def test_augmentations_keep_geometry_plausible():
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(500, 3)).astype(np.float32) * 10
    rotated = random_rotate_z(xyz, np.random.default_rng(1), p=1.0)
    assert np.allclose(
        np.linalg.norm(rotated[:, :2], axis=1), np.linalg.norm(xyz[:, :2], axis=1), atol=1e-3
    )
    assert np.allclose(rotated[:, 2], xyz[:, 2])
    flipped = random_flip(xyz, np.random.default_rng(2), p=1.0)
    assert np.allclose(flipped, xyz * [-1, -1, 1])
    jittered = random_jitter(xyz, rng)
    assert np.abs(jittered - xyz).max() <= 0.02 + 1e-6
    scaled = augment_points(xyz, rng)
    ratio = np.linalg.norm(scaled, axis=1).mean() / np.linalg.norm(xyz, axis=1).mean()
    assert 0.89 < ratio < 1.11


def test_sphere_crop_keeps_nearest_share():
    rng = np.random.default_rng(0)
    xyz = rng.uniform(-10, 10, (1000, 3)).astype(np.float32)
    kept = sphere_crop(xyz, rng, 0.8)
    assert len(kept) == 800 and len(np.unique(kept)) == 800
    assert len(sphere_crop(xyz, rng, 0.8, max_points=100)) == 100


def test_build_sample_crops_and_keeps_targets_aligned():
    rng = np.random.default_rng(0)
    points = [rng.uniform(-20, 20, (300, 3)).astype(np.float32) for _ in range(2)]
    classes = [np.full(300, 1), np.full(300, 3)]
    sample = build_sample(
        points, [np.zeros(300)] * 2, classes, 0.5, 2, rng, augment=True, max_voxels=150
    )
    assert len(sample.point) == len(sample.target) <= 150
    # scan 1 carries class 3 only, scan 0 class 1 only: targets follow the kept points' scan
    assert torch.equal(sample.target == 3, sample.point.tn == 1)
    assert int(sample.point.grid_coord.min()) == 0


def test_lovasz_is_zero_for_perfect_and_ignores_label_zero():
    target = torch.tensor([1, 1, 3, 3, 2, 0])
    perfect = torch.full((6, 4), -20.0)
    perfect[torch.arange(6), target] = 20.0
    perfect[5] = torch.tensor([-20.0, -20.0, -20.0, 20.0])  # wrong, but on an ignored point
    assert float(lovasz_softmax(perfect, target)) == pytest.approx(0.0, abs=1e-6)
    losses = mos_loss(perfect, target)
    assert float(losses["loss"]) == pytest.approx(0.0, abs=1e-6)
    uniform = torch.zeros(6, 4)
    assert float(mos_loss(uniform, target)["ce"]) == pytest.approx(np.log(4), rel=1e-5)
    assert float(mos_loss(uniform, torch.zeros(6, dtype=torch.long))["loss"]) == 0.0


def test_block_parameters_get_a_tenth_of_the_learning_rate():
    model = MambaMOS(preset("cpu", **TINY_MODEL))
    optimizer, scheduler = make_optimizer(
        model, 1e-3, TrainSettings(data=[], out=""), total_steps=100
    )
    other, block, context = optimizer.param_groups
    assert block["lr"] == pytest.approx(other["lr"] * 0.1)
    assert context["lr"] == pytest.approx(other["lr"] * 10)  # the zero-initialised window context
    assert other["weight_decay"] == block["weight_decay"] == 0.005
    names = {id(p): n for n, p in model.named_parameters()}
    assert all("block" in names[id(p)] for p in block["params"])
    assert sorted(names[id(p)] for p in context["params"]) == [
        "backbone.embedding.window_context.weight",
        "head_window_context.weight",
    ]
    assert not any(
        "block" in names[id(p)] or "window_context" in names[id(p)] for p in other["params"]
    )
    for _ in range(5):
        optimizer.step()
        scheduler.step()
    assert scheduler.get_last_lr()[0] > 1e-4  # warming up towards the OneCycle peak


def test_training_writes_log_and_checkpoint_and_resumes(sequence, tmp_path):
    settings = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "run"),
        model_overrides=TINY_MODEL,
        epochs=2,
        max_steps=2,
        save_every_s=0.0,
        lr=1e-3,
    )
    last, _ = run_training(settings)
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2]
    assert all(np.isfinite(r["loss"]) and r["samples_per_s"] > 0 for r in log)
    state = torch.load(last, weights_only=True)
    assert state["step"] == 2 and "optimizer" in state and state["settings"]["epochs"] == 2
    settings.max_steps = 5
    last, model = run_training(settings)
    assert torch.load(last, weights_only=True)["step"] == 5
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2, 3, 4, 5]
    loaded = load_model(last)  # the training checkpoint is also a model checkpoint
    assert loaded.config == model.config
    for key, value in model.state_dict().items():
        assert torch.equal(value, loaded.state_dict()[key])


def test_collate_batches_samples(sequence):
    dataset = MultiScanDataset([sequence], num_scans=3, grid_size=0.5)
    point, target = collate_samples([dataset[0], dataset[1]])
    assert point.batch_size == 2 and len(point) == len(target)


def test_training_can_start_from_given_weights(sequence, tmp_path):
    first = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "a"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=1,
        lr=1e-3,
    )
    start, trained = run_training(first)
    second = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "b"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=0,
        lr=1e-3,
        init=str(start),
    )
    _, initialized = run_training(second)  # no step taken: the weights are the given ones
    for key, value in trained.state_dict().items():
        assert torch.equal(value, initialized.state_dict()[key])
    assert torch.load(tmp_path / "b" / "last.pt", weights_only=True)["step"] == 0


def test_train_only_changes_the_named_parameters_alone(sequence, tmp_path):
    first = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "a"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=1,
        lr=1e-3,
    )
    start, before = run_training(first)
    only = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "b"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=3,
        lr=1e-2,
        init=str(start),
        train_only="head_window_context",
        window_augment={"single": 0.5},
    )
    _, after = run_training(only)
    changed = [
        key
        for key, value in after.state_dict().items()
        if not torch.equal(value, before.state_dict()[key])
    ]
    assert changed == ["head_window_context.weight"]
    with pytest.raises(ValueError, match="names no parameter"):
        run_training(
            TrainSettings(
                data=[str(sequence)],
                out=str(tmp_path / "c"),
                model_overrides=TINY_MODEL,
                epochs=1,
                max_steps=1,
                train_only="no_such_parameter",
            )
        )


def test_keep_fixed_leaves_the_named_parameters_as_the_init_has_them(sequence, tmp_path):
    first = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "a"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=1,
        lr=1e-3,
        window_augment={"single": 0.5},
    )
    start, before = run_training(first)
    body = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "b"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=2,
        lr=1e-2,
        init=str(start),
        keep_fixed="head_window_context",
        window_augment={"single": 0.5},
    )
    _, after = run_training(body)
    changed = {
        key
        for key, value in after.state_dict().items()
        if not torch.equal(value, before.state_dict()[key])
    }
    assert "head_window_context.weight" not in changed
    assert len(changed) > 10  # the body trained
    with pytest.raises(ValueError, match="names no parameter"):
        run_training(
            TrainSettings(
                data=[str(sequence)],
                out=str(tmp_path / "c"),
                model_overrides=TINY_MODEL,
                epochs=1,
                max_steps=1,
                keep_fixed="no_such_parameter",
            )
        )


def test_frozen_batch_norm_trains_with_the_running_statistics(sequence, tmp_path):
    settings = TrainSettings(
        data=[str(sequence)],
        out=str(tmp_path / "run"),
        model_overrides=TINY_MODEL,
        epochs=1,
        max_steps=2,
        lr=1e-3,
        freeze_batch_norm=True,
    )
    torch.manual_seed(settings.seed)
    fresh = MambaMOS(preset("cpu", **TINY_MODEL)).state_dict()
    _, model = run_training(settings)
    trained = model.state_dict()
    stats = [
        k for k in trained if k.endswith(("running_mean", "running_var", "num_batches_tracked"))
    ]
    assert stats and all(torch.equal(trained[k], fresh[k]) for k in stats)
    assert not torch.equal(trained["seg_head.weight"], fresh["seg_head.weight"])  # the rest trains


def test_a_resumed_run_ends_where_an_uninterrupted_one_does(sequence, tmp_path):
    def settings(folder: str, steps: int) -> TrainSettings:
        return TrainSettings(
            data=[str(sequence)],
            out=str(tmp_path / folder),
            model_overrides=TINY_MODEL,
            epochs=2,
            max_steps=steps,
            save_every_s=0.0,
            lr=1e-3,
        )

    _, straight = run_training(settings("straight", 4))
    run_training(settings("resumed", 2))
    _, resumed = run_training(settings("resumed", 4))  # from last.pt at step 2
    for key, value in straight.state_dict().items():
        assert torch.allclose(value, resumed.state_dict()[key], atol=1e-6), key
