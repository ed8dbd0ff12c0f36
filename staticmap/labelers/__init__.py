"""Per-point moving beliefs for every scan: MambaMOS, ground truth (oracle) or none.

Every labeler follows ``LabelerProtocol``: it consumes ``(scan, pose)`` pairs in order and
yields ``(scan, moving_log_odds)`` in the same order, where ``moving_log_odds`` is (N,) float32
(positive = moving). ``make_labeler(config)`` picks one by name.
"""

from staticmap.labelers.base import LabelerProtocol, make_labeler
from staticmap.labelers.config import LabelerConfig
from staticmap.labelers.fusion import LogOddsFusion, logit, probability

__all__ = [
    "LabelerConfig",
    "LabelerProtocol",
    "LogOddsFusion",
    "logit",
    "make_labeler",
    "probability",
]
