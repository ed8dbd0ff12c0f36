"""What the writers share: frame file names and per-scan optional values."""

from __future__ import annotations

from typing import Any


def scan_name(frame: int) -> str:
    """File stem of a frame: six digits, as in KITTI."""
    return f"{frame:06d}"


class OptionalColumn:
    """Collects one optional per-scan value (a pose, a flag); all scans have it or none do."""

    def __init__(self, what: str):
        self.what = what
        self.values: list[Any] = []
        self.missing = 0

    def add(self, frame: int, value: Any) -> None:
        if value is None:
            self.missing += 1
        else:
            self.values.append(value)
        if self.values and self.missing:
            raise ValueError(f"frame {frame}: some scans have {self.what} and some do not")

    @property
    def present(self) -> bool:
        return bool(self.values)
