"""Weights shipped inside the package, loaded by name (``default``: see docs/model_card.md)."""

from __future__ import annotations

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent
# The shipped weights used when none are named (docs/model_card.md).
DEFAULT_WEIGHTS = "default"


def shipped_names() -> list[str]:
    return sorted(path.stem for path in WEIGHTS_DIR.glob("*.pt"))


def resolve_weights(name_or_path: str | Path) -> Path:
    """A path as given if it exists (or looks like a path), else the shipped file of that name."""
    path = Path(name_or_path)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    shipped = WEIGHTS_DIR / f"{name_or_path}.pt"
    if shipped.exists():
        return shipped
    from staticmap.errors import DataError

    raise DataError(path, f"no such checkpoint file or shipped weights (shipped: {shipped_names() or 'none'})")

