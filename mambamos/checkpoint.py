"""Saving and loading MambaMOS weights: our files and official Pointcept ``model_best.pth`` files.

Our format is a dict ``{"format": "mambamos", "version": 1, "config": {...}, "state_dict": {...}}``
written atomically. Official files are ``{"state_dict": ..., "optimizer": ..., "scheduler": ...}``
with keys optionally prefixed ``module.`` (DDP); they are read with a restricted tolerant
unpickler, their key names are the ones our model uses, and the configuration is read back from
the tensor shapes (the ``paper`` preset for the released weights).
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import torch

from mambamos.errors import DataError
from mambamos.files.atomic import atomic_path
from mambamos.model import MambaMOS
from mambamos.presets import ModelConfig, preset
from mambamos.unpickle import tolerant_pickle
from mambamos.weights.contents import check_ours

log = logging.getLogger(__name__)
FORMAT = "mambamos"
WINDOW_CONTEXT_KEY = "backbone.embedding.window_context.weight"  # absent from official files
HEAD_CONTEXT_KEY = "head_window_context.weight"  # absent from official files


def save_checkpoint(model: MambaMOS, path: str | Path, extra: dict | None = None) -> None:
    payload = {
        "format": FORMAT,
        "version": 1,
        "config": model.config.as_dict(),
        "state_dict": model.state_dict(),
        **(extra or {}),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def _read(path: Path) -> object:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise DataError(path, "no such checkpoint file") from None
    except Exception as error:  # noqa: BLE001 - torch raises many types for foreign pickles
        log.info(
            "%s: not loadable with weights_only (%s); using the tolerant unpickler",
            path,
            type(error).__name__,
        )
    try:
        return torch.load(
            path, map_location="cpu", weights_only=False, pickle_module=tolerant_pickle
        )
    except Exception as error:  # noqa: BLE001
        raise DataError(path, f"cannot read checkpoint: {error}") from error


def _checked_contents(raw: dict, path: Path) -> tuple[dict, dict]:
    """The ``config`` and ``state_dict`` of one of our checkpoints, type-checked."""
    problem = check_ours(raw, torch.is_tensor)
    if problem is not None:
        raise DataError(path, problem)
    return raw["config"], raw["state_dict"]


def official_state_dict(raw: object, path: Path) -> dict[str, torch.Tensor]:
    """The weights of an official checkpoint (wrapped or not), without the ``module.`` prefix."""
    state = raw.get("state_dict", raw) if isinstance(raw, dict) else None
    if not isinstance(state, dict) or not state:
        raise DataError(path, "checkpoint holds no state_dict")
    out = {}
    for key, value in state.items():
        if not isinstance(value, torch.Tensor):
            raise DataError(path, f"state_dict entry {key!r} is not a tensor")
        out[key[len("module.") :] if key.startswith("module.") else key] = value
    return out


def infer_config(state: dict[str, torch.Tensor], base: ModelConfig | None = None) -> ModelConfig:
    """Stage widths and depths, SSM state size and expansion, MLP ratio from tensor shapes."""
    base = base or preset("paper")

    def depths_and_channels(part: str) -> dict[int, tuple[int, int]]:
        found: dict[int, list[int]] = {}
        pattern = re.compile(rf"^backbone\.{part}\.{part}(\d+)\.block(\d+)\.norm1\.0\.weight$")
        for key, value in state.items():
            match = pattern.match(key)
            if match:
                found.setdefault(int(match[1]), []).append(value.shape[0])
        return {s: (len(v), v[0]) for s, v in found.items()}

    enc, dec = depths_and_channels("enc"), depths_and_channels("dec")
    if not enc or sorted(enc) != list(range(len(enc))) or sorted(dec) != list(range(len(dec))):
        raise ValueError("state_dict does not look like a MambaMOS model")
    channels = enc[0][1]
    a_log = state["backbone.enc.enc0.block0.attn.mamba.A_log"]
    fc1 = state["backbone.enc.enc0.block0.mlp.0.fc1.weight"]
    context = state.get(WINDOW_CONTEXT_KEY)
    return ModelConfig(
        **{
            **base.as_dict(),
            "window_context": context is not None,
            "head_context": HEAD_CONTEXT_KEY in state,
            "num_scans": base.num_scans if context is None else context.shape[1],
            "in_channels": state["backbone.embedding.stem.0.weight"].shape[1] + 1,
            "num_classes": state["seg_head.weight"].shape[0],
            "enc_depths": tuple(enc[s][0] for s in range(len(enc))),
            "enc_channels": tuple(enc[s][1] for s in range(len(enc))),
            "dec_depths": tuple(dec[s][0] for s in range(len(dec))),
            "dec_channels": tuple(dec[s][1] for s in range(len(dec))),
            "d_state": a_log.shape[1],
            "expand": a_log.shape[0] // channels,
            "d_conv": state["backbone.enc.enc0.block0.attn.mamba.conv1d.weight"].shape[-1],
            "mlp_ratio": fc1.shape[0] / channels,
        }
    )


def flip_head_context(state: dict) -> dict:
    """The same function with the head context read the other way: W p = W 1 - W (1 - p), so the
    head's bias takes W 1 and the context -W (and back: the map is its own inverse)."""
    weight = state[HEAD_CONTEXT_KEY]
    return {
        **state,
        HEAD_CONTEXT_KEY: -weight,
        "seg_head.bias": state["seg_head.bias"] + weight.sum(dim=1),
    }


def load_model(path: str | Path, config: ModelConfig | None = None) -> MambaMOS:
    """A model from our checkpoint or from an official one (``model_best.pth``), on the CPU.
    A bare name such as ``default`` names weights shipped in ``mambamos/weights/``."""
    from mambamos.weights import check_weights

    path = check_weights(path)  # a regular file that starts as a checkpoint does
    raw = _read(path)
    saved_absence = False  # the head context's form in the file (official files have none)
    if isinstance(raw, dict) and raw.get("format") == FORMAT:
        saved_config, state = _checked_contents(raw, path)
        saved_absence = bool(saved_config.get("head_context_absence", False))
        try:
            config = config or ModelConfig.from_dict(saved_config)
        except (TypeError, ValueError, KeyError) as error:
            raise DataError(
                path,
                f"checkpoint's config does not describe a MambaMOS model "
                f"({type(error).__name__}: {error})",
            ) from None
    else:
        state = official_state_dict(raw, path)
        try:
            config = config or infer_config(state)
        except (KeyError, ValueError) as error:
            raise DataError(path, f"not a MambaMOS checkpoint ({error})") from error
    model = MambaMOS(config)
    for wanted, key in (
        (config.window_context, WINDOW_CONTEXT_KEY),
        (config.head_context, HEAD_CONTEXT_KEY),
    ):
        if wanted and key not in state:
            # Weights trained without this context: it starts at zero and outputs stay identical.
            log.info("%s: no %s in the weights; adding it zero-initialised", path, key)
            state = {**state, key: model.state_dict()[key]}
    if (
        config.head_context
        and HEAD_CONTEXT_KEY in state
        and saved_absence != config.head_context_absence
    ):
        state = flip_head_context(state)
        log.info(
            "%s: %s converted from scan %s to scan %s (same outputs)",
            path,
            HEAD_CONTEXT_KEY,
            *(("absence", "presence") if saved_absence else ("presence", "absence")),
        )
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as error:
        raise DataError(path, f"weights do not fit the model: {error}") from error
    return model.eval()


def convert_official(source: str | Path, target: str | Path) -> MambaMOS:
    """Read an official checkpoint and write it in our format; returns the loaded model."""
    model = load_model(source)
    save_checkpoint(model, target, extra={"converted_from": str(source)})
    log.info("converted %s -> %s", source, target)
    return model
