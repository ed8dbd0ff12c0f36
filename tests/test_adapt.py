"""Self-adaptation: pseudo-labels of a simulated drive, a tiny fine-tune, the CLI, build --adapt."""

import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from mambamos.checkpoint import load_model, save_checkpoint
from mambamos.cli import app as mambamos_app
from mambamos.labels import mos_classes
from mambamos.model import MambaMOS
from mambamos.presets import preset
from mambamos.training.adapt import FineTuneSettings, TargetWindows, fine_tune, target_score
from staticmap.adapt import AdaptConfig, pseudo_labels
from staticmap.adapt.run import adapt_sequence, split_frames
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.errors import DataError
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from tests.adapt_scene import street_scans
from tests.mambamos_tiny import TINY_MODEL

FRAMES = 20


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    path = tmp_path_factory.mktemp("adapt") / "street"
    write_semantic_kitti(path, street_scans(FRAMES), progress=False)
    return path


@pytest.fixture(scope="module")
def labels(sim):
    sequence = open_sequence(sim)
    return sequence, pseudo_labels(sequence, sequence.poses, progress=False)


@pytest.fixture(scope="module")
def tiny_weights(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("tiny") / "tiny.pt"
    save_checkpoint(MambaMOS(preset("cpu", **TINY_MODEL)), path)
    return path


def quick(tiny_weights, **fields) -> AdaptConfig:
    return AdaptConfig(init=str(tiny_weights), steps=3, check_frames=2, min_moving=0, **fields)


def test_pseudo_labels_are_precise_and_look_both_ways_in_time(labels):
    sequence, pseudo = labels
    truth = [mos_classes(sequence[k].labels) for k in range(len(sequence))]
    guess = np.concatenate(pseudo.targets)
    every = np.concatenate(truth)
    moving, static = guess == 3, guess == 1
    assert moving.sum() > 500 and static.sum() > 0.3 * len(guess)
    assert (every[moving] == 3).mean() >= 0.99  # precision
    assert np.isin(every[static], (1, 2)).mean() >= 0.99  # (a car the ego follows is seen in place)
    assert (moving & (every == 3)).sum() >= 0.8 * (every == 3).sum()  # recall
    # The first scan's movers are seen through only by later scans, the last scan's only by
    # earlier ones: both carry moving pseudo-labels.
    for k in (0, FRAMES - 1):
        hits = (pseudo.targets[k] == 3) & (truth[k] == 3)
        assert hits.sum() >= 500, k
    assert pseudo.counts["moving"] + pseudo.counts["static"] + pseudo.counts["ignored"] == len(
        guess
    )


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_a_tiny_fine_tune_learns_the_targets(labels, tiny_weights):
    sequence, pseudo = labels
    model = load_model(tiny_weights)
    windows = TargetWindows(
        sequence,
        sequence.poses,
        pseudo.targets,
        range(FRAMES),
        model.config.num_scans,
        model.config.grid_size,
        max_voxels=3000,
    )
    before = target_score(model, sequence, sequence.poses, pseudo.targets, [4, 12])
    result = fine_tune(model, windows, FineTuneSettings(steps=40, lr=1e-2), progress=False)
    after = target_score(model, sequence, sequence.poses, pseudo.targets, [4, 12])
    assert result.steps == 40 and result.loss_last < result.loss_first
    assert after["score"] > before["score"]
    assert not model.training


def test_fine_tune_stops_at_its_time_limit(labels, tiny_weights):
    sequence, pseudo = labels
    model = load_model(tiny_weights)
    windows = TargetWindows(
        sequence, sequence.poses, pseudo.targets, range(FRAMES), 3, 0.5, max_voxels=3000
    )
    assert (
        fine_tune(
            model, windows, FineTuneSettings(steps=1000, max_seconds=0.5), progress=False
        ).steps
        < 1000
    )


def test_held_out_frames_are_in_no_training_window():
    train, checked = split_frames(100, AdaptConfig(holdout_share=0.2, check_frames=5))
    assert train == list(range(80)) and checked == [80, 85, 90, 94, 99]
    assert split_frames(10, AdaptConfig(holdout_share=0.0))[1] == []


def test_adapt_writes_loadable_weights_and_a_card(labels, tiny_weights, tmp_path):
    sequence, pseudo = labels
    result = adapt_sequence(
        sequence,
        sequence.poses,
        sequence.poses,
        tmp_path / "a.pt",
        quick(tiny_weights),
        progress=False,
        labels=pseudo,
    )
    assert result.summary["steps"] == 3 and result.summary["pseudo_labels"] == pseudo.counts
    assert load_model(result.weights).config.num_scans == 3
    card = result.card.read_text()
    assert str(sequence.path) in card and "moving" in card and "steps" in card
    held = result.summary["held_out_frames"]
    assert held and min(held) >= result.summary["training_frames"]


def test_a_check_that_gets_worse_keeps_the_starting_weights(labels, tiny_weights, tmp_path):
    sequence, pseudo = labels
    result = adapt_sequence(
        sequence,
        sequence.poses,
        sequence.poses,
        tmp_path / "b.pt",
        quick(tiny_weights, min_gain=1000.0),
        progress=False,
        labels=pseudo,
    )
    assert not result.adopted and "min_gain" in result.summary["reason"]
    start, written = load_model(tiny_weights).state_dict(), load_model(result.weights).state_dict()
    assert all(torch.equal(start[key], written[key]) for key in start)
    assert "unchanged" in result.card.read_text()


def test_bad_input_is_refused_with_the_file_named(labels, tiny_weights, tmp_path):
    sequence, pseudo = labels
    with pytest.raises(DataError, match="a.ckpt"):
        adapt_sequence(
            sequence, sequence.poses, sequence.poses, tmp_path / "a.ckpt", quick(tiny_weights)
        )
    with pytest.raises(DataError, match="poses for"):
        pseudo_labels(sequence, sequence.poses[:3], progress=False)
    with pytest.raises(DataError, match="frame 2"):
        targets = list(pseudo.targets)
        targets[2] = targets[2][:-1]
        TargetWindows(sequence, sequence.poses, targets, [4], 3, 0.5)[0]


def test_mambamos_adapt_cli_writes_weights_card_and_labels(sim, tiny_weights, tmp_path):
    out = tmp_path / "w.pt"
    result = CliRunner().invoke(
        mambamos_app,
        [
            "adapt",
            str(sim),
            "--out",
            str(out),
            "--weights",
            str(tiny_weights),
            "--steps",
            "2",
            "--labels",
            str(tmp_path / "pred"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert load_model(out) is not None and (tmp_path / "w.md").exists()
    assert len(list((tmp_path / "pred" / "predictions").glob("*.label"))) == FRAMES


@pytest.mark.slow
def test_build_adapt_writes_the_weights_beside_the_map_and_names_them(sim, tiny_weights, tmp_path):
    config = BuildConfig.model_validate(
        {
            "poses": {"source": "ground-truth"},
            "labeler": {"weights": str(tiny_weights), "window": 3},
            "output": {"picture": False, "labels": False},
            "adapt": {"enabled": True, "steps": 2, "check_frames": 2, "min_moving": 0},
        }
    )
    report = build_static_map(open_sequence(sim), config, tmp_path / "map", progress=False)
    assert report["adapted_weights"] == "adapted_weights.pt"
    assert report["adapted_card"] == "adapted_weights.md"
    assert (tmp_path / "map" / "adapted_weights.md").read_text().startswith("# Model card")
    saved = json.loads((tmp_path / "map" / "report.json").read_text())
    assert saved["adapted_weights"] == "adapted_weights.pt" and saved["adaptation"]["steps"] == 2
    assert "adapt" in saved["seconds"]
    load_model(tmp_path / "map" / "adapted_weights.pt")


def test_build_adapt_needs_the_mambamos_labeler(sim, tmp_path):
    config = BuildConfig.model_validate(
        {
            "poses": {"source": "ground-truth"},
            "labeler": {"name": "none"},
            "adapt": {"enabled": True},
        }
    )
    with pytest.raises(DataError, match="adapts MambaMOS"):
        build_static_map(open_sequence(sim), config, tmp_path / "map", progress=False)


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_staticmap_build_adapt_flag_names_the_weights(sim, tiny_weights, tmp_path):
    from staticmap.cli import app

    (tmp_path / "c.yaml").write_text(
        "labeler: {window: 3}\noutput: {picture: false, labels: false}\n"
        "adapt: {steps: 1, check_frames: 1, min_moving: 0}\n"
    )
    result = CliRunner().invoke(
        app,
        [
            "build",
            str(sim),
            "--out",
            str(tmp_path / "map"),
            "--adapt",
            "--weights",
            str(tiny_weights),
            "--poses",
            "ground-truth",
            "-c",
            str(tmp_path / "c.yaml"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "adapted_weights.pt" in result.output
    assert (
        json.loads((tmp_path / "map" / "report.json").read_text())["adapted_weights"]
        == "adapted_weights.pt"
    )
