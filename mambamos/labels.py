"""The label vocabulary of both packages: SemanticKITTI ids, the moving / movable classes
and MambaMOS's 4 classes (``mos_classes``)."""

from __future__ import annotations

import numpy as np

# Semantic ids (lower 16 bits of a .label entry) used by the generator and the readers.
NAMES: dict[int, str] = {
    0: "unlabeled",
    1: "outlier",
    9: "static",
    10: "car",
    11: "bicycle",
    13: "bus",
    15: "motorcycle",
    16: "on-rails",
    18: "truck",
    20: "other-vehicle",
    30: "person",
    31: "bicyclist",
    32: "motorcyclist",
    40: "road",
    44: "parking",
    48: "sidewalk",
    49: "other-ground",
    50: "building",
    51: "fence",
    52: "other-structure",
    60: "lane-marking",
    70: "vegetation",
    71: "trunk",
    72: "terrain",
    80: "pole",
    81: "traffic-sign",
    99: "other-object",
    250: "movable",
    251: "moving",
    252: "moving-car",
    253: "moving-bicyclist",
    254: "moving-person",
    255: "moving-motorcyclist",
    256: "moving-on-rails",
    257: "moving-bus",
    258: "moving-truck",
    259: "moving-other-vehicle",
}

MOVABLE_IDS = (10, 11, 13, 15, 16, 18, 20, 30, 31, 32, 250)
STATIC_ID = 9  # the ids a build or a prediction writes into .label files
MOVING_ID = 251

# MambaMOS's 4 classes (network output and training target), as the official
# ``get_learning_map``: ignored (unlabeled, outlier), static, movable at rest, moving.
MOS_IGNORED, MOS_STATIC, MOS_MOVABLE, MOS_MOVING = 0, 1, 2, 3


def semantic(labels: np.ndarray) -> np.ndarray:
    """Semantic ids: the lower 16 bits of SemanticKITTI labels."""
    return (np.asarray(labels) & 0xFFFF).astype(np.uint16)


def is_moving(labels: np.ndarray) -> np.ndarray:
    """True where the label is one of the moving classes 251-259."""
    sem = semantic(labels)
    return (sem >= 251) & (sem <= 259)


def mos_classes(labels: np.ndarray) -> np.ndarray:
    """The 4-class MOS target (``MOS_*``) of SemanticKITTI labels (instance bits are ignored)."""
    ids = semantic(labels).astype(np.int64)
    out = np.full(ids.shape, MOS_IGNORED, dtype=np.int64)
    out[(ids == STATIC_ID) | ((ids >= 40) & (ids <= 99))] = MOS_STATIC
    out[np.isin(ids, MOVABLE_IDS)] = MOS_MOVABLE
    out[(ids >= 251) & (ids <= 259)] = MOS_MOVING
    return out


def name(semantic_id: int) -> str:
    return NAMES.get(int(semantic_id), f"class-{int(semantic_id)}")
