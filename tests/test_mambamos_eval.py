"""The MOS evaluation protocol against hand-computed IoUs, and the eval command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mambamos_tiny import TINY_MODEL, write_tiny_sequence
from typer.testing import CliRunner

from mambamos.checkpoint import save_checkpoint
from mambamos.cli import app
from mambamos.frontend import evaluate_sequence
from mambamos.inference.evaluate import MOSEvaluator, format_result
from mambamos.model import MambaMOS
from mambamos.presets import preset


def test_iou_matches_hand_computation():
    # classes: 0 unlabeled, 1 static, 2 movable, 3 moving
    target = np.array([0, 0, 1, 1, 2, 2, 3, 3, 3, 3])
    predicted = np.array([3, 3, 3, 1, 3, 2, 3, 3, 2, 1])
    # ignored: the two unlabeled points (even though predicted moving);
    # FP: static->moving (idx 2), movable->moving (idx 4); TP: idx 6, 7;
    # FN: moving->movable (idx 8, movable is not moving), moving->static (idx 9).
    points = np.zeros((10, 3))
    points[:, 0] = [5, 5, 5, 25, 60, 5, 5, 30, 70, 10]
    evaluator = MOSEvaluator()
    evaluator.add(predicted, target, points)
    result = evaluator.result()
    assert (
        result["moving"]["tp"] == 2 and result["moving"]["fp"] == 2 and result["moving"]["fn"] == 2
    )
    assert result["moving"]["iou"] == pytest.approx(2 / 6)
    assert result["moving"]["recall"] == pytest.approx(0.5)
    assert result["moving"]["precision"] == pytest.approx(0.5)
    near, mid, far = (result["by_distance"][k] for k in ("< 20 m", "20-50 m", ">= 50 m"))
    # < 20 m: idx 2 (FP), 5 (TN), 6 (TP), 9 (FN) -> 1 / 3
    assert near["iou"] == pytest.approx(1 / 3) and near["points"] == 4
    # 20-50 m: idx 3 (TN), 7 (TP) -> 1
    assert mid["iou"] == pytest.approx(1.0)
    # >= 50 m: idx 4 (FP), 8 (FN) -> 0
    assert far["iou"] == pytest.approx(0.0) and far["tp"] == 0


def test_counts_accumulate_over_frames_not_averaged():
    evaluator = MOSEvaluator()
    points = np.ones((4, 3))
    evaluator.add(np.array([3, 1, 1, 3]), np.array([3, 3, 3, 1]), points)  # TP 1, FN 2, FP 1 -> 1/4
    evaluator.add(np.array([3, 3]), np.array([3, 3]), points[:2])  # TP 2 -> 1
    assert evaluator.result()["moving"]["iou"] == pytest.approx(3 / 6)  # micro, not (1/4 + 1) / 2
    assert evaluator.result()["frames"] == 2
    text = format_result(evaluator.result())
    assert "moving IoU 50.00 %" in text and "20-50 m" in text


def test_mismatched_shapes_raise():
    with pytest.raises(ValueError):
        MOSEvaluator().add(np.zeros(3), np.zeros(4), np.zeros((3, 3)))


@pytest.fixture(scope="module")
def tiny_setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    sequence = write_tiny_sequence(root / "seq", frames=3)
    model = MambaMOS(preset("cpu", **TINY_MODEL))
    save_checkpoint(model, root / "tiny.pt")
    return root, sequence, model


def test_evaluate_sequence_scores_only_current_labelled_points(tiny_setup):
    from staticmap.datasets import open_sequence

    root, sequence, model = tiny_setup
    seq = open_sequence(sequence)
    result = evaluate_sequence(model, seq, progress=False)
    labelled = sum(int((seq[k].labels != 0).sum()) for k in range(len(seq)))
    assert result["frames"] == 3
    assert result["moving"]["points"] == labelled
    assert sum(v["points"] for v in result["by_distance"].values()) == labelled


def test_eval_command_json(tiny_setup):
    root, sequence, _ = tiny_setup
    result = CliRunner().invoke(
        app,
        [
            "eval",
            "--weights",
            str(root / "tiny.pt"),
            "--data",
            str(sequence),
            "--json",
            "--max-frames",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    scores = json.loads(result.output)["sequences"][str(sequence)]
    assert scores["frames"] == 2 and set(scores["by_distance"]) == {"< 20 m", "20-50 m", ">= 50 m"}
