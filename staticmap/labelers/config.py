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
    stride: int = Field(
        4,
        ge=1,
        description="k: predict every k-th window only (and the last); each scan is "
        "still fused from about F/k windows, at 1/k of the network's cost (4 kept the map's "
        "quality of every window on the benchmark drives, 8 lost some: docs/benchmarks.md); "
        "1: every window. At most the window (a larger stride leaves scans in no window)",
    )
    threads: int = Field(
        1,
        ge=1,
        description="torch CPU threads for MambaMOS: 1 by default, as more threads were "
        "10-20x slower on a busy 2-core machine; raise it on an idle machine with many cores",
    )
    device: str = Field(
        "cpu",
        description="torch device of the network: cpu, cuda, cuda:1, or auto (cuda when "
        "torch sees a GPU); on CUDA the selective scan uses the mamba_ssm kernel when it "
        "imports (model.scan_backend auto)",
    )
    threshold: float = Field(
        0.5,
        gt=0.0,
        lt=1.0,
        description="a point with fused moving probability above this is moving",
    )
    gate: bool = Field(
        False,
        description="MambaMOS's flags pass the visibility gate (mambamos.inference.visibility): "
        "a cluster of flagged points counts as moving only where another scan of its window "
        "saw its place free or its old place is seen through now; the others count as no "
        "evidence (probability 0.5)",
    )
    oracle_confidence: float = Field(
        0.99, gt=0.5, lt=1.0, description="probability the oracle gives its ground-truth answer"
    )
