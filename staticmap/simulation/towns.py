"""Town layout settings: the route through a grid of blocks, street width, building density.

The defaults (``route=None``, no extra setback, the old gaps) give the single-block loop the
generator always made, bit for bit. A route (``staticmap.simulation.routes``) makes a town of
several blocks where the ego revisits streets, some in the opposite direction.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, Field, model_validator

from staticmap.simulation import road as cross
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.routes import ROUTES, RoadRoute, route_nodes

RouteName = Literal["perimeter", "three_blocks", "grid_tour"]


class TownConfig(BaseModel):
    route: Optional[RouteName] = Field(
        None,
        description="None: the single-block loop (world.block_width x block_height); "
        "perimeter: round a grid of blocks_x x blocks_y blocks; three_blocks (3 x 1) and "
        "grid_tour (2 x 2): routes that drive streets twice, some in the opposite direction",
    )
    blocks_x: int = Field(1, ge=1, le=6, description="blocks along x (each world.block_width)")
    blocks_y: int = Field(1, ge=1, le=6, description="blocks along y (each world.block_height)")
    facade_setback: float = Field(
        0.0,
        ge=0.0,
        le=20.0,
        description="m added to the building line "
        "(14.5 m from the centre line): a wider street between facades",
    )
    building_gap: float = Field(
        1.0,
        gt=0.0,
        le=10.0,
        description="scale of the gaps between "
        "buildings (1.5-9 m): below 1 denser rows, above 1 sparser",
    )

    @model_validator(mode="after")
    def _grid_of_the_route(self) -> "TownConfig":
        if self.route in ROUTES:
            grid = ROUTES[self.route][0]
            fields = self.model_fields_set
            if {"blocks_x", "blocks_y"} & fields and (self.blocks_x, self.blocks_y) != grid:
                raise ValueError(f"route {self.route} runs on {grid[0]} x {grid[1]} blocks")
            self.blocks_x, self.blocks_y = grid
        return self


def make_road(
    town: TownConfig, block_width: float, block_height: float, corner_radius: float
) -> RoadLoop:
    """The centre line the town is built along and the ego drives."""
    if town.route is None:
        return RoadLoop(block_width, block_height, corner_radius)
    nodes = route_nodes(town.route, town.blocks_x, town.blocks_y)
    return RoadRoute(nodes, block_width, block_height, corner_radius)


def clear_of_return_passes(agents: list, town: TownConfig) -> list:
    """Agents that keep out of the lane a pass in the opposite direction drives.

    A street driven twice is one street: the second pass drives the first's inner oncoming lane
    (+1.6 m), where cars of the first pass's oncoming traffic go its way; the ego would drive
    through them. The other lanes keep their traffic.
    """
    if town.route is None:
        return agents
    lane = cross.ONCOMING_LANES[0]
    return [a for a in agents if a.lateral is not None or abs(a.offset - lane) > 1.0]
