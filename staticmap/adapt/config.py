"""Settings of self-adaptation: the pseudo-labels and the fine-tune that learns from them."""

from __future__ import annotations

from pydantic import BaseModel, Field


class PseudoLabelConfig(BaseModel):
    """Which points of the user's own drive are labelled, and how, without any labels.

    Moving: the point's voxel is seen through by rays of other scans, earlier or later (the
    integrator's free-space test over the whole sequence). Static: its voxel is persistently hit
    from many viewpoints (the persistence guard's test, ``integrator.guard``) and never seen
    through. Everything else is left out of the loss."""

    min_free_scans: int = Field(
        2,
        ge=1,
        description="scans that must see a voxel through before its points are labelled "
        "moving: the build removes at 1, but a label that teaches the network must be surer (one "
        "grazing ray through a pose-error gap would teach it that a wall moves)",
    )
    holdout_every: int = Field(
        0,
        ge=0,
        description="scans held out of the free-space evidence (0: every scan's rays "
        "count): pseudo-labels want all the evidence the drive has",
    )


class AdaptConfig(BaseModel):
    """Fine-tune the shipped weights on the drive with its pseudo-labels, on the CPU."""

    init: str = Field("default", description="weights to start from (file or shipped name)")
    steps: int = Field(
        240,
        ge=0,
        description="fine-tune steps (one window each): the default fits a "
        "15-minute budget for a 100-scan 64-beam drive on one core, with the pseudo-labels, "
        "the check and the labelling",
    )
    max_seconds: float = Field(
        540.0,
        gt=0.0,
        description="stop fine-tuning after this many seconds, whatever ``steps`` "
        "says: the time/quality setting on a slow or busy machine",
    )
    lr: float = Field(
        3e-4,
        gt=0.0,
        description="peak learning rate (OneCycle): 5x below the 1.5e-3 the default "
        "weights were trained with, as noisy labels and one drive must nudge the weights, "
        "not retrain them",
    )
    max_voxels: int = Field(
        14_000,
        ge=1000,
        description="sphere-crop every window to at most this many voxels: the "
        "crop the default weights were trained with",
    )
    holdout_share: float = Field(
        0.2,
        ge=0.0,
        lt=1.0,
        description="the last share of the drive is held out of the "
        "fine-tune (no training window holds one of its scans): its pseudo-labels decide whether "
        "the adapted weights are kept (0: no check, always keep them)",
    )
    check_frames: int = Field(
        12,
        ge=1,
        description="held-out frames scored before and after (evenly spread): each "
        "costs two network passes",
    )
    min_gain: float = Field(
        1.0,
        description="keep the adapted weights only when the held-out pseudo-label score "
        "(mean IoU of moving and static against the pseudo-labels) rises by at least this many "
        "points; otherwise the starting weights are written unchanged. Not 0: the check scores "
        "only the easy, pseudo-labelled points of a few frames, so a small gain there can come "
        "with a loss against the truth",
    )
    min_moving: int = Field(
        200,
        ge=0,
        description="pseudo-labelled moving points a drive needs in its training part "
        "to adapt at all: fewer teach only 'everything is static'",
    )
    threads: int = Field(
        1, ge=1, description="torch CPU threads (more were slower on a busy machine)"
    )
    seed: int = Field(0, description="seeds the window order, crops and augmentations")
    pseudo: PseudoLabelConfig = Field(
        default_factory=PseudoLabelConfig, description="how the drive labels itself"
    )


class BuildAdaptConfig(AdaptConfig):
    """``staticmap build --adapt``: adapt the labeler's weights to the drive before labelling it."""

    enabled: bool = Field(
        False,
        description="run the self-adaptation first; the map is then "
        "labelled with the adapted weights, written beside it",
    )
    weights_name: str = Field(
        "adapted_weights.pt",
        pattern=r"^[\w.-]+\.pt$",
        description="file name of the adapted weights in the output folder "
        "(the card beside it: .md)",
    )
