"""Settings of the returns real sensors give and a clean ray-cast does not.

All default to off (a solid world that returns every ray), so old seeds reproduce. Every draw
is fresh per scan (seeded by (seed, frame)), so the same static surface gives a different
point set in every scan, as real vegetation, glass and thin structures do.
"""

from __future__ import annotations

from pydantic import BaseModel, Field


class ReturnsConfig(BaseModel):
    vegetation_porosity: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="probability that a ray reaching a tree crown, bush or "
        "hedge passes into it instead of returning from its hull (0: solid, the old behaviour)",
    )
    vegetation_interior: float = Field(
        0.6,
        ge=0.0,
        le=1.0,
        description="of the rays that pass into vegetation, the share that "
        "returns from a random depth inside it (leaves, twigs); the rest pass through",
    )
    glass_pass: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="share of rays that pass through a glass facade (world.glass_facades)",
    )
    glass_behind: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="of the rays through glass, the share "
        "that returns from what is behind it; the rest give no return "
        "(specular reflection away from the sensor)",
    )
    thin_return: float = Field(
        1.0,
        ge=0.0,
        le=1.0,
        description="probability that a ray hitting a wire "
        "or thin pole returns: thinner than the beam, they give few returns",
    )
    mixed_pixels: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="share of neighbouring returns across "
        "a depth edge whose range is blended between foreground and background",
    )
    mixed_pixel_edge: float = Field(
        1.0,
        gt=0.0,
        description="range jump between neighbouring rays that counts as a depth edge, metres",
    )
    self_return_scans: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="share of scans with returns from the ego car's own body "
        "(hood, trunk) at 1-3 m, labelled static (9). When > 0 the body also blocks the rays it is in "
        "the way of, in every scan",
    )
    self_return_share: float = Field(
        0.05,
        ge=0.0,
        le=1.0,
        description="in such a scan, the share of the rays hitting the body at 1-3 m that return",
    )
