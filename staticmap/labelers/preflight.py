"""The labeler's settings checked before any work: weights and device, in well under a second.

A wrong ``--weights`` or a ``--device cuda`` on a CPU-only torch used to fail only once the
labeler loaded, after the whole odometry. These checks load nothing: the weights file is
opened and its first bytes read; the device is judged from torch's installed version where
that tells (a ``+cpu`` build has no CUDA), and only otherwise by importing torch.
"""

from __future__ import annotations

import re
from importlib import metadata

from staticmap.errors import DataError
from staticmap.labelers.config import LabelerConfig

_DEVICE = re.compile(r"^(cpu|auto|cuda(:\d+)?)$")


def check_labeler(config: LabelerConfig) -> None:
    """DataError when the MambaMOS labeler could not start with ``config``."""
    if config.name != "mambamos":
        return
    from staticmap.labelers.mambamos import check_weights_file

    check_weights_file(config.weights)
    check_device(config.device)


def check_device(device: str) -> None:
    """DataError unless ``device`` (cpu, auto, cuda, cuda:N) can be used by this torch."""
    if not _DEVICE.match(device):
        raise DataError(None, f"labeler.device {device!r}: expected cpu, cuda, cuda:N or auto")
    if device in ("cpu", "auto"):
        return
    hint = (
        "install a CUDA build of torch (STATICMAP_TORCH=... bash scripts/setup.sh, see the "
        "README) or use --device cpu"
    )
    try:
        version = metadata.version("torch")
    except metadata.PackageNotFoundError:
        raise DataError(None, "torch is not installed: run bash scripts/setup.sh") from None
    if "+cpu" in version:
        raise DataError(
            None,
            f"labeler.device {device!r}: this torch ({version}) is a CPU "
            f"build without CUDA; {hint}",
        )
    import torch

    if not torch.cuda.is_available():
        raise DataError(
            None, f"labeler.device {device!r}: torch {version} sees no CUDA GPU; {hint}"
        )
    index = int(device.partition(":")[2] or 0)
    if index >= torch.cuda.device_count():
        raise DataError(
            None, f"labeler.device {device!r}: only {torch.cuda.device_count()} CUDA device(s)"
        )
