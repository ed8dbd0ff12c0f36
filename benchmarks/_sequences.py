"""Simulated benchmark sequences, written once to disk so every method reads the same scans.

Shared by bench_static_map.py and compare_removal.py. A folder is reused only when the
simulation settings stored next to it (simulation.json) match; otherwise it is rewritten, so a
changed --frames or --beams never silently scores an old sequence.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from staticmap.datasets import write_semantic_kitti
from staticmap.simulation import SimulationConfig, simulate

SETTINGS_FILE = "simulation.json"


def drive(
    frames: int,
    seed: int,
    beams: int = 64,
    columns: int = 1024,
    speed: float | None = None,
    rate_hz: float | None = None,
    relief: float | None = None,
    **traffic,
) -> SimulationConfig:
    """A drive that starts moving at once (no standstill), with traffic fields overridden
    (``rate_hz``: the scan rate; ``relief``: the scale of the ground's slopes and bumps)."""
    config = SimulationConfig(frames=frames, seed=seed, standstill=0.0)
    config.sensor.beams, config.sensor.columns = beams, columns
    if speed is not None:
        config.speed = speed
    if rate_hz is not None:
        config.rate_hz = rate_hz
    if relief is not None:
        config.world.relief = relief
    for name, value in traffic.items():
        if not hasattr(config.traffic, name):
            raise ValueError(f"unknown traffic setting {name!r}")
        setattr(config.traffic, name, value)
    return config


def ensure_sequence(folder: Path, config: SimulationConfig) -> Path:
    """``folder`` holding ``config``'s SemanticKITTI sequence, simulated and written if needed."""
    folder = Path(folder)
    settings = config.model_dump(mode="json")
    stored = folder / SETTINGS_FILE
    if stored.exists() and json.loads(stored.read_text()) == settings:
        return folder
    if folder.exists():
        shutil.rmtree(folder)
    write_semantic_kitti(folder, simulate(config), progress=False)
    stored.write_text(json.dumps(settings, indent=2) + "\n")
    return folder
