"""Self-adaptation of a drive: pseudo-labels, fine-tune, held-out check, weights and model card.

The last ``holdout_share`` of the drive is held out: no training window holds one of its scans.
The held-out frames' pseudo-labels score the starting and the adapted weights (``target_score``);
the adapted weights are kept only when the score rises by ``min_gain``, else the starting
weights are written unchanged (the card says which). Either way ``out`` holds loadable weights.
"""

from __future__ import annotations

import copy
import logging
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mambamos.files.atomic import write_text
from staticmap.adapt.card import card_text
from staticmap.adapt.config import AdaptConfig
from staticmap.adapt.pseudo_labels import PseudoLabels, pseudo_labels
from staticmap.errors import DataError
from staticmap.integrator import IntegratorConfig

logger = logging.getLogger(__name__)


@dataclass
class Adaptation:
    weights: Path
    card: Path
    adopted: bool  # False: the starting weights were written unchanged
    summary: dict
    tuned_state: dict | None = None  # the fine-tuned weights, kept or not (benchmarks score both)


def card_path(weights: str | Path) -> Path:
    """The model card beside a weights file: ``adapted.pt`` -> ``adapted.md``."""
    return Path(weights).with_suffix(".md")


def split_frames(count: int, config: AdaptConfig) -> tuple[list[int], list[int]]:
    """Training frames (windows ending there hold no held-out scan) and the held-out frames
    scored by the check (``check_frames`` of them, evenly spread over the held-out tail)."""
    held = round(count * config.holdout_share) if config.holdout_share > 0 else 0
    if config.holdout_share > 0:
        held = max(held, 1)
    if count - held < 1:
        raise ValueError(f"{count} scans leave none to train on after holding out {held}")
    tail = np.arange(count - held, count)
    checked = (
        np.unique(
            tail[
                np.linspace(0, len(tail) - 1, min(config.check_frames, len(tail)))
                .round()
                .astype(int)
            ]
        )
        if held
        else np.zeros(0, int)
    )
    return list(range(count - held)), [int(k) for k in checked]


def adapt_sequence(
    sequence,
    poses: np.ndarray,
    window_poses: np.ndarray,
    out: str | Path,
    config: AdaptConfig | None = None,
    integrator: IntegratorConfig | None = None,
    progress: bool = True,
    labels: PseudoLabels | None = None,
    work_dir: str | Path | None = None,
) -> Adaptation:
    """Adapt ``config.init`` to ``sequence`` and write the weights to ``out`` (+ the card).

    ``poses`` place the scans in the map (pseudo-labels); ``window_poses`` put each network
    window in its current frame (the build's MOS poses: odometry). ``labels``: pseudo-labels
    already made for this drive (benchmarks score them), else they are made here, with the
    map's per-scan files in a temporary folder inside ``work_dir`` (default: the system's)."""
    import torch

    from staticmap.adapt.network import (
        fine_tune_network,
        load_network,
        save_network,
        score_network,
    )

    config = config or AdaptConfig()
    path = getattr(sequence, "path", None)
    out = Path(out)
    if out.suffix != ".pt":
        raise DataError(
            out, "adapted weights need a .pt file name (the card goes beside it as .md)"
        )
    if len(sequence) < 2:
        raise DataError(path, f"self-adaptation needs at least 2 scans, got {len(sequence)}")
    torch.set_num_threads(config.threads)
    started = time.monotonic()
    if labels is None:
        labels = pseudo_labels(sequence, poses, integrator, config.pseudo, progress, work_dir)
    elif len(labels.targets) != len(sequence):
        raise DataError(
            path, f"{len(labels.targets)} pseudo-labelled scans for {len(sequence)} scans"
        )
    labelled_at = time.monotonic()
    train_frames, check_frames = split_frames(len(sequence), config)
    model = load_network(config.init)
    initial = copy.deepcopy(model.state_dict())
    train_counts = labels.count(train_frames)
    summary = {
        "source_sequence": str(path),
        "scans": len(sequence),
        "init": str(config.init),
        "pseudo_labels": labels.counts,
        "pseudo_labels_training": train_counts,
        "training_frames": len(train_frames),
        "held_out_frames": check_frames,
        "pseudo_label_seconds": round(labelled_at - started, 1),
        "steps": 0,
        "lr": config.lr,
        "machine": f"{platform.machine()} {platform.processor()}".strip(),
    }
    check = (
        (lambda: score_network(model, sequence, window_poses, labels.targets, check_frames))
        if check_frames
        else None
    )
    if train_counts["moving"] < config.min_moving:
        adopted, reason = (
            False,
            (
                f"{train_counts['moving']} pseudo-labelled moving points in the "
                f"training part, under min_moving = {config.min_moving}"
            ),
        )
    else:
        summary["check_before"] = check() if check else None
        tuned = fine_tune_network(
            model, sequence, window_poses, labels.targets, train_frames, config, progress
        )
        summary.update(
            steps=tuned.steps,
            fine_tune_seconds=round(tuned.seconds, 1),
            loss_first=round(tuned.loss_first, 4),
            loss_last=round(tuned.loss_last, 4),
        )
        summary["check_after"] = check() if check else None
        adopted, reason = _verdict(summary.get("check_before"), summary["check_after"], config)
    tuned_state = copy.deepcopy(model.state_dict()) if summary["steps"] else None
    if not adopted:
        model.load_state_dict(initial)
        logger.warning("self-adaptation: keeping the starting weights %s (%s)", config.init, reason)
    summary.update(adopted=adopted, reason=reason, seconds=round(time.monotonic() - started, 1))
    save_network(model, out, extra={"adaptation": summary})
    write_text(card_path(out), card_text(out.name, summary))
    return Adaptation(
        weights=out, card=card_path(out), adopted=adopted, summary=summary, tuned_state=tuned_state
    )


def _verdict(before: dict | None, after: dict | None, config: AdaptConfig) -> tuple[bool, str]:
    if before is None or after is None:
        return True, "no held-out frames: kept unchecked (holdout_share = 0)"
    gain = after["score"] - before["score"]
    if not np.isfinite(gain):
        return False, "the held-out frames hold no pseudo-labelled point"
    if gain < config.min_gain:
        return False, (
            f"held-out pseudo-label score {before['score']:.2f} -> {after['score']:.2f}"
            f" (gain {gain:+.2f} < min_gain {config.min_gain:+.2f})"
        )
    return True, f"held-out pseudo-label score {before['score']:.2f} -> {after['score']:.2f}"
