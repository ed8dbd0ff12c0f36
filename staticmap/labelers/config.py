"""The labeler's settings (the ``labeler:`` section of a build's config.yaml)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field


class LabelerConfig(BaseModel):
    name: Literal["mambamos", "oracle", "none"] = Field(
        "mambamos", description="mambamos (learned), oracle (ground-truth labels), none (raw)"
    )
    weights: Path | None = Field(None, description="MambaMOS weights; None = the default weights")
    window: int = Field(8, ge=1, description="F: scans per MambaMOS window")
    threads: int = Field(
        1, ge=1, description="torch CPU threads for MambaMOS: 1 by default, as more threads were "
        "10-20x slower on a busy 2-core machine; raise it on an idle machine with many cores")
    threshold: float = Field(
        0.5, gt=0.0, lt=1.0, description="a point with fused moving probability above this is moving"
    )
    oracle_confidence: float = Field(
        0.99, gt=0.5, lt=1.0, description="probability the oracle gives its ground-truth answer"
    )
