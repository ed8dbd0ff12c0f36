"""The online mapper's side of a MambaMOS labeler whose network runs in its own process.

With ``online.labeler_process`` the network lives in ``WindowProcess``; the mapper itself only
needs the labeler's name and its window and stride (``CausalLabels``'). Loading the weights in
the mapper's process too cost it 200 MB (torch and the model: 77 -> 276 MB on the 1,000-scan
simulated drive), so the window is read from the checkpoint's stored settings without torch
(``mambamos.weights.contents.peek``), as ``MambaMOSLabeler`` clamps it.
"""

from __future__ import annotations

import logging
import zipfile
from collections.abc import Sequence

import numpy as np

from mambamos.presets import ModelConfig
from mambamos.weights import DEFAULT_WEIGHTS, check_weights
from mambamos.weights.contents import peek
from staticmap.labelers import make_labeler
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.online_config import OnlineSettings
from staticmap.pipeline.online_network import WindowProcess
from staticmap.scan import Scan

logger = logging.getLogger(__name__)

_FORMAT = "mambamos"  # ``mambamos.checkpoint.FORMAT`` (that module imports torch)


def saved_window(config: LabelerConfig) -> int | None:
    """The window of the labeler ``config`` makes (``config.window``, at most the scans its
    weights were trained on), from the checkpoint's settings; None where the file does not
    store them (an official checkpoint: its window comes from its tensors' shapes)."""
    path = check_weights(config.weights or DEFAULT_WEIGHTS)
    try:
        raw = peek(path)
    except (ValueError, zipfile.BadZipFile, OSError, EOFError) as error:
        logger.debug("%s: no settings to peek (%s)", path, error)
        return None
    if not isinstance(raw, dict) or raw.get("format") != _FORMAT:
        return None
    saved = raw.get("config")
    scans = saved.get("num_scans") if isinstance(saved, dict) else None
    if scans is None:
        scans = ModelConfig().num_scans
    if not isinstance(scans, int) or scans < 1:
        return None
    if config.window > scans:
        logger.warning(
            "window %d > the %d scans the weights were trained on; using %d",
            config.window,
            scans,
            scans,
        )
    return min(config.window, scans)


class RemoteLabeler:
    """Stands for ``MambaMOSLabeler`` in the mapper's process: its name, window and stride
    (``stride`` at most the window); the windows are predicted in ``WindowProcess``."""

    name = "mambamos"
    needs_labels = False

    def __init__(self, window: int, stride: int):
        self.window = window
        self.stride = min(stride, window)
        if self.stride < stride:
            logger.warning("stride %d > the window %d; using %d", stride, window, self.stride)

    def predict(self, window: Sequence[Scan], poses: np.ndarray) -> list[np.ndarray]:
        """Never called here: ``CausalLabels`` hands every window to its ``remote``."""
        raise RuntimeError("the windows are predicted in the network's process")


def online_labeler(
    config: LabelerConfig, online: OnlineSettings
) -> tuple[object, WindowProcess | None]:
    """(the labeler, the network's process or None) for the labeler ``config`` and the
    mapper's ``online`` settings. With the network in a process of its own the mapper keeps a
    ``RemoteLabeler`` (no weights loaded twice); the labeler itself where the checkpoint does
    not say its window, or where the network runs in the mapper's process."""
    in_process = online.background and online.labeler_process
    if config.name == "mambamos" and in_process:
        window = saved_window(config)
        if window is not None:
            return RemoteLabeler(window, config.stride), WindowProcess(config)
    labeler = make_labeler(config)
    remote = None
    if in_process and hasattr(labeler, "predict"):  # a windowed labeler (MambaMOS)
        remote = WindowProcess(config)
    return labeler, remote
