"""Elevation tables of the LiDAR models the simulator knows, selected by name or beam count."""

from __future__ import annotations

from typing import Literal

import numpy as np

SensorModel = Literal["hdl-64e", "hdl-32e", "vlp-16", "os1-64", "os1-128"]
MODEL_BEAMS: dict[str, int] = {
    "hdl-64e": 64,
    "hdl-32e": 32,
    "vlp-16": 16,
    "os1-64": 64,
    "os1-128": 128,
}
_BEAMS_MODEL = {64: "hdl-64e", 32: "hdl-32e", 16: "vlp-16"}


def model_elevations_deg(model: str) -> np.ndarray:
    """Elevation angles in degrees, top beam first."""
    if model == "hdl-64e":  # two blocks with 1/3 and 1/2 degree spacing
        return np.concatenate([np.linspace(2.0, -8.33, 32), np.linspace(-8.83, -24.33, 32)])
    if model == "hdl-32e":
        return np.linspace(10.67, -30.67, 32)
    if model == "vlp-16":
        return np.linspace(15.0, -15.0, 16)
    if model in ("os1-64", "os1-128"):  # Ouster OS1 gen2: 45 deg spread, uniform
        return np.linspace(22.5, -22.5, MODEL_BEAMS[model])
    raise ValueError(f"unknown sensor model {model!r}; known: {', '.join(MODEL_BEAMS)}")


def beam_elevations(beams: int, model: str | None = None) -> np.ndarray:
    """Elevation angles in radians, top beam first: the model's table, else by beam count."""
    if model is None:
        model = _BEAMS_MODEL.get(beams)
    degrees = np.linspace(2.0, -24.9, beams) if model is None else model_elevations_deg(model)
    return np.deg2rad(degrees)
