"""Returns that real surfaces give and a clean ray-cast does not.

- Vegetation is not a solid hull: a ray may pass into a crown, bush or hedge and come back
  from leaves at a random depth inside it, or pass through to what lies behind.
- Glass passes a share of rays: some return from behind it, the rest never come back.
- Wires and thin poles are thinner than the beam: most rays that graze them pass on.
- At a depth edge the beam footprint straddles both surfaces: the range is a blend.

Draws come from the scan's own generator, so every scan sees a fresh set of leaves.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation.config_returns import ReturnsConfig
from staticmap.simulation.lidar import RayCaster
from staticmap.simulation.shapes import GLASS, THIN, VEGETATION


def _replace(hit: dict, rows: np.ndarray, new: dict) -> None:
    for key, values in new.items():
        hit[key][rows] = values


def _pass_through(caster: RayCaster, rays: np.ndarray, hit: dict, rows: np.ndarray) -> dict:
    """Hits behind the solid each of ``rows`` entered (its own back faces skipped)."""
    solid = caster.solid(hit["primitive"][rows])
    beyond = caster.cast_beyond(rays[rows], hit["range"][rows])
    for _ in range(2):  # the far side of the solid itself, then (rarely) a second face of it
        again = np.flatnonzero(
            (caster.solid(beyond["primitive"]) == solid) & np.isfinite(beyond["range"])
        )
        if not len(again):
            break
        more = caster.cast_beyond(rays[rows[again]], beyond["range"][again])
        for key in beyond:
            beyond[key][again] = more[key]
    return beyond


def _vegetation(caster, rays, hit, config: ReturnsConfig, rng) -> None:
    entering = (caster.material(hit["primitive"]) == VEGETATION) & (
        rng.random(len(rays)) < config.vegetation_porosity
    )
    rows = np.flatnonzero(entering)
    if not len(rows):
        return
    entry = hit["range"][rows]
    inner = caster.cast_beyond(rays[rows], entry)  # far side of the crown, or a trunk inside it
    inside = rng.random(len(rows)) < config.vegetation_interior
    depth = entry + rng.random(len(rows)) * np.where(
        np.isfinite(inner["range"]), inner["range"] - entry, 0.5
    )
    hit["range"][rows[inside]] = depth[inside]
    through = rows[~inside]
    _replace(hit, through, _pass_through(caster, rays, hit, through))


def _glass(caster, rays, hit, config: ReturnsConfig, rng) -> None:
    passing = (caster.material(hit["primitive"]) == GLASS) & (
        rng.random(len(rays)) < config.glass_pass
    )
    behind = passing & (rng.random(len(rays)) < config.glass_behind)
    rows = np.flatnonzero(behind)
    # What is behind the glass: the interior (the building's far wall) or the street beyond.
    _replace(hit, rows, caster.cast_beyond(rays[rows], hit["range"][rows]))
    lost = np.flatnonzero(passing & ~behind)
    hit["range"][lost], hit["kind"][lost] = np.inf, 0


def _thin(caster, rays, hit, config: ReturnsConfig, rng) -> None:
    missed = (caster.material(hit["primitive"]) == THIN) & (
        rng.random(len(rays)) >= config.thin_return
    )
    rows = np.flatnonzero(missed)
    _replace(hit, rows, _pass_through(caster, rays, hit, rows))


def static_resolver(config: ReturnsConfig, rng: np.random.Generator):
    """A ``resolve`` callback for ``RayCaster.cast``; None when every surface is solid."""
    steps = [
        (config.vegetation_porosity > 0, _vegetation),
        (config.glass_pass > 0, _glass),
        (config.thin_return < 1, _thin),
    ]
    active = [step for on, step in steps if on]
    if not active:
        return None

    def resolve(caster: RayCaster, rays: np.ndarray, hit: dict) -> None:
        for step in active:
            step(caster, rays, hit, config, rng)

    return resolve


def mix_edges(
    ranges: np.ndarray, columns: int, share: float, edge: float, rng: np.random.Generator
) -> np.ndarray:
    """Ranges with a ``share`` of the returns next to a depth edge (a jump of more than ``edge``
    to a neighbour in azimuth) blended towards that neighbour's range.

    Only azimuth neighbours count: neighbouring beams on the ground lie metres apart in range
    (the rings spread with distance), which is no edge."""
    grid = ranges.reshape(columns, -1)
    mixed = grid.copy()
    done = np.zeros(grid.shape, bool)
    finite = np.isfinite(grid)
    for other in (np.roll(grid, 1, 0), np.roll(grid, -1, 0)):  # azimuth wraps round
        step = np.where(finite & np.isfinite(other), other - np.where(finite, grid, 0.0), 0.0)
        pick = (np.abs(step) > edge) & ~done & (rng.random(grid.shape) < share)
        weight = rng.uniform(0.1, 0.9, grid.shape)
        mixed[pick] = (grid + weight * step)[pick]
        done |= pick
    return mixed.reshape(-1)
