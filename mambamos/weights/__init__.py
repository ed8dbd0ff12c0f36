"""Weights shipped inside the package, loaded by name (``default``: see docs/model_card.md)."""

from __future__ import annotations

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent
# The shipped weights used when none are named (docs/model_card.md).
DEFAULT_WEIGHTS = "default"


def shipped_names() -> list[str]:
    return sorted(path.stem for path in WEIGHTS_DIR.glob("*.pt"))


# Older and candidate weights (v1-v3, ft5-ft7: docs/model_card.md) are not package data: they live in the
# repository's top-level weights/ folder, found by name from a source checkout only.
REPOSITORY_WEIGHTS_DIR = WEIGHTS_DIR.parents[1] / "weights"
FORMER_NAMES = ("v1", "v2", "v3", "ft5", "ft6", "ft7", "ft8", "ft9")


def resolve_weights(name_or_path: str | Path) -> Path:
    """A path as given if it exists (or looks like a path), else the shipped file of that name,
    else (a source checkout) the file of that name in the repository's weights/ folder."""
    path = Path(name_or_path)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    for folder in (WEIGHTS_DIR, REPOSITORY_WEIGHTS_DIR):
        candidate = folder / f"{name_or_path}.pt"
        if candidate.exists():
            return candidate
    from mambamos.errors import DataError

    if str(name_or_path) in FORMER_NAMES:
        raise DataError(
            path,
            f"the {name_or_path} weights are not shipped in the package: they are "
            f"weights/{name_or_path}.pt in the staticmap repository; pass that file's path",
        )
    raise DataError(
        path, f"no such checkpoint file or shipped weights (shipped: {shipped_names() or 'none'})"
    )


# A checkpoint is a zip archive (torch.save since torch 1.6) or a bare pickle (older files).
_CHECKPOINT_MAGIC = (b"PK\x03\x04", b"\x80")


def check_weights(name_or_path: str | Path) -> Path:
    """The weights' path, checked without loading them (no torch import): a regular, readable
    file that starts as a checkpoint does; else a DataError naming it. A build calls this
    before any work, so a wrong ``--weights`` fails at once, not after the odometry."""
    from mambamos.errors import DataError
    from mambamos.files.reading import LIMITS, open_regular

    path = resolve_weights(name_or_path)
    if not path.exists():
        raise DataError(path, "no such checkpoint file")
    with open_regular(path, "checkpoint", limit=LIMITS["checkpoint"]) as (handle, _size):
        try:
            head = handle.read(4)
        except OSError as error:
            raise DataError(path, f"cannot read checkpoint ({error.strerror})") from None
    if not head.startswith(_CHECKPOINT_MAGIC):
        raise DataError(
            path,
            "not a checkpoint (neither a torch zip archive nor a pickle): "
            "give a file written by mambamos train, or an official model_best.pth",
        )
    from mambamos.weights.contents import TensorMark, check_ours, peek

    try:
        raw = peek(path)
    except Exception as error:  # noqa: BLE001 - a damaged pickle or archive raises many types
        raise DataError(path, f"cannot read checkpoint: {error}") from None
    if isinstance(raw, dict) and raw.get("format") == "mambamos":
        problem = check_ours(raw, lambda value: isinstance(value, TensorMark))
        if problem is not None:
            raise DataError(path, problem)
    return path
