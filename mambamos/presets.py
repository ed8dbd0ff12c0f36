"""Model configurations: ``paper`` (the official SemanticKITTI-MOS sizes) and ``cpu`` (small)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace


@dataclass(frozen=True)
class ModelConfig:
    in_channels: int = 5  # x, y, z, intensity, tn
    num_classes: int = 4  # unlabeled, static, movable, moving
    enc_depths: tuple[int, ...] = (2, 2, 2, 6, 2)
    enc_channels: tuple[int, ...] = (32, 64, 128, 256, 512)
    dec_depths: tuple[int, ...] = (2, 2, 2, 2)
    dec_channels: tuple[int, ...] = (64, 64, 128, 256)
    orders: tuple[str, ...] = ("z", "z-trans", "hilbert", "hilbert-trans")
    d_state: int = 16
    d_conv: int = 5
    expand: int = 2
    mlp_ratio: float = 4.0
    drop_path: float = 0.3
    tcbe_dropout: float = 0.3
    grid_size: float = 0.09  # metres; data-side, kept with the model it was trained for
    num_scans: int = 8
    scan_backend: str = "auto"
    scan_chunk: int = 64
    order_seed: int = 0  # seeds the pooling order shuffles in eval mode (deterministic outputs)
    # Adds each sample's scan presence to the TCBE features (mambamos.blocks.window_context): without it
    # a lone scan is flagged as a mover. Off in the official layout; zero-initialised when on.
    window_context: bool = False
    # The same presence, mapped straight to an offset of the class logits (zero-initialised): a window
    # with no older scan carries no motion evidence whatever it looks like, and the head can learn
    # that prior without the features having to carry it through every BatchNorm and stage.
    head_context: bool = False
    # The head context reads which scans are *missing* (1 - presence) instead of which are there: a
    # full window then gets no offset at all, so the lone-scan prior cannot shift full windows. With
    # presence, stage 8 of issue 10 also moved full windows towards static (-0.23 IoU on 64 beams).
    head_context_absence: bool = False

    def __post_init__(self) -> None:
        stages = len(self.enc_depths)
        if (
            len(self.enc_channels) != stages
            or len(self.dec_depths) != stages - 1
            or len(self.dec_channels) != stages - 1
        ):
            raise ValueError(
                "need len(enc_depths) == len(enc_channels) == len(dec_depths) + 1 == len(dec_channels) + 1"
            )

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "ModelConfig":
        known = {
            k: tuple(v) if isinstance(v, list) else v
            for k, v in values.items()
            if k in cls.__dataclass_fields__
        }
        return cls(**known)


PRESETS: dict[str, ModelConfig] = {
    "paper": ModelConfig(),
    # Small enough to train on two CPU cores in about an hour and to label a 64-beam 8-scan
    # window in well under a second of one core: 0.25 m voxels, one block per stage, narrow stages,
    # 8 SSM states and no SSM expansion (d_inner = C); the window context (issue 10) on.
    "cpu": ModelConfig(
        enc_depths=(1, 1, 1, 1, 1),
        enc_channels=(16, 32, 48, 64, 96),
        dec_depths=(1, 1, 1, 1),
        dec_channels=(16, 32, 48, 64),
        d_state=8,
        expand=1,
        mlp_ratio=2.0,
        drop_path=0.1,
        grid_size=0.25,
        window_context=True,
        head_context=True,
    ),
}


def preset(name: str, **overrides) -> ModelConfig:
    """A named preset, optionally with fields replaced."""
    if name not in PRESETS:
        raise KeyError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return replace(PRESETS[name], **overrides)
