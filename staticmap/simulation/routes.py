"""Towns of several blocks: the ego's route through a street grid, with revisits either way.

``RoadRoute`` is a closed route through a grid of ``blocks_x`` by ``blocks_y`` blocks (each
``block_width`` by ``block_height`` metres between street centre lines), given as the grid
nodes it passes. It has the interface of ``RoadLoop`` (arc-length frame, lateral offset,
straights, speed limit), so the terrain, buildings, furniture, traffic and the ego follow it
unchanged. A street the route drives twice is one street: the lateral offset of a point is to
the nearest centre line, so the second pass sees the same facades, and a pass in the other
direction drives the oncoming lane of the first (1.6 m left of its centre line instead of
right). Turns are quarter circles of ``corner_radius``; U-turns are not allowed.

Named routes (``TownConfig.route``):
- ``perimeter``: round the outside of the grid, counter-clockwise (one big block).
- ``three_blocks``: 3 x 1 blocks; the middle block's bottom street is driven east, later west.
- ``grid_tour``: 2 x 2 blocks, all 12 streets; four of them are driven twice, once each way.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from staticmap.simulation.road import RoadLoop

ROUTES: dict[str, tuple[tuple[int, int], tuple[tuple[int, int], ...]]] = {
    "three_blocks": (
        (3, 1),
        ((0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (2, 0), (1, 0), (1, 1), (0, 1)),
    ),
    "grid_tour": (
        (2, 2),
        (
            (0, 0),
            (1, 0),
            (2, 0),
            (2, 1),
            (1, 1),
            (0, 1),
            (0, 2),
            (1, 2),
            (2, 2),
            (2, 1),
            (2, 0),
            (1, 0),
            (1, 1),
            (1, 2),
            (0, 2),
            (0, 1),
        ),
    ),
}


def route_nodes(route: str, blocks_x: int, blocks_y: int) -> tuple[tuple[int, int], ...]:
    """Grid nodes a named route passes, in order (closed: the last leads back to the first)."""
    if route == "perimeter":
        return ((0, 0), (blocks_x, 0), (blocks_x, blocks_y), (0, blocks_y))
    if route not in ROUTES:
        raise ValueError(f"unknown route {route!r}; known: perimeter, {', '.join(ROUTES)}")
    grid, nodes = ROUTES[route]
    if (blocks_x, blocks_y) != grid:
        raise ValueError(
            f"route {route} runs on {grid[0]} x {grid[1]} blocks, not {blocks_x} x {blocks_y}"
        )
    return nodes


class RoadRoute(RoadLoop):
    """A closed route through the grid, centred on the origin, parametrised by arc length."""

    def __init__(
        self, nodes, block_width: float, block_height: float, radius: float, spacing: float = 0.05
    ):
        grid = np.asarray(nodes, dtype=np.float64)
        corners = (grid - grid.max(axis=0) / 2) * [block_width, block_height]
        self.corner_radius = radius
        pieces, straight = [], []
        count = len(corners)
        for k in range(count):
            here, ahead = corners[k], corners[(k + 1) % count]
            heading = _unit(ahead - here)
            start = here + heading * (radius if _turns(corners, k) else 0.0)
            end = ahead - heading * (radius if _turns(corners, k + 1) else 0.0)
            if np.dot(end - start, heading) < 0:
                raise ValueError(f"route leg {k} is shorter than its two turns ({2 * radius} m)")
            n = max(int(np.linalg.norm(end - start) / spacing), 1)
            pieces.append(start + (end - start) * (np.arange(n) / n)[:, None])
            straight.append(np.ones(n, bool))
            if _turns(corners, k + 1):
                arc = _quarter_arc(
                    ahead, heading, _unit(corners[(k + 2) % count] - ahead), radius, spacing
                )
                pieces.append(arc)
                straight.append(np.zeros(len(arc), bool))
        points, self.straight = np.concatenate(pieces), np.concatenate(straight)
        # Start halfway along the first leg, so the drive begins on a straight.
        start = int(len(pieces[0]) // 2)
        self.points, self.straight = np.roll(points, -start, axis=0), np.roll(self.straight, -start)
        steps = np.linalg.norm(np.diff(self.points, axis=0, append=self.points[:1]), axis=1)
        self.arc = np.concatenate([[0.0], np.cumsum(steps)[:-1]])
        self.length = float(steps.sum())
        tangent = np.roll(self.points, -1, axis=0) - np.roll(self.points, 1, axis=0)
        self.tangents = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
        self._tree = cKDTree(self.points)


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _turns(corners: np.ndarray, k: int) -> bool:
    """Whether the route turns at node ``k`` (modulo the count); a U-turn is an error."""
    count = len(corners)
    before, here, after = corners[(k - 1) % count], corners[k % count], corners[(k + 1) % count]
    cos = float(np.dot(_unit(here - before), _unit(after - here)))
    if cos < -0.5:
        raise ValueError(f"the route turns back on itself at node {k % count}")
    return cos < 0.5


def _quarter_arc(
    node: np.ndarray, heading_in: np.ndarray, heading_out: np.ndarray, radius: float, spacing: float
) -> np.ndarray:
    """Points of the quarter circle from ``radius`` before ``node`` to ``radius`` after it."""
    left = np.array([-heading_in[1], heading_in[0]])
    side = 1.0 if np.dot(left, heading_out) > 0 else -1.0  # +1: a left turn
    centre = node - heading_in * radius + left * side * radius
    start_angle = np.arctan2(*(node - heading_in * radius - centre)[::-1])
    n = max(int(np.pi / 2 * radius / spacing), 1)
    angles = start_angle + side * np.arange(n) / n * np.pi / 2
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], 1)
