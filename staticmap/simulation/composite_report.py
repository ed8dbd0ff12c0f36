"""What composition drew and what it placed: one record per drawn object, and a warning with the
kinds and speeds that fitted nowhere (so that a biased population is never silent)."""

from __future__ import annotations

import logging
from collections import Counter

from staticmap.simulation.composite_draw import Draw
from staticmap.simulation.composite_paths import Mover

log = logging.getLogger(__name__)
SPEED_BANDS = (0.0, 1.0, 2.0, 4.0, 8.0)  # m/s, lower edges of the bands a warning counts in


def draw_record(item: Draw, mover: Mover | None, tries: int, overlapping: bool) -> dict:
    """Kind, cruise speed (m/s, 0 standing), stop-and-go, crossing (as drawn; ``crossed``: as
    placed), lateral offset (along the street), whether it was placed, after how many tries, and
    whether it may overlap objects placed before (none was clear of them)."""
    return {
        "kind": item.kind,
        "standing": item.cruise == 0,
        "cruise": item.cruise,
        "stop_and_go": item.stop_and_go,
        "crossing": item.crossing,
        "crossed": mover is not None and mover.along is None and item.cruise > 0,
        "offset": None if mover is None or mover.along is None else mover.offset,
        "placed": mover is not None,
        "tries": tries,
        "overlapping": mover is not None and overlapping,
        "instance": None if mover is None else mover.instance,
    }


def _band(speed: float) -> str:
    low = max(edge for edge in SPEED_BANDS if speed >= edge)
    higher = [edge for edge in SPEED_BANDS if edge > low]
    return f"{low:g}-{higher[0]:g} m/s" if higher else f">={low:g} m/s"


def warn_unplaced(path, draws: list[dict], placed: int, count: int, standing: bool) -> None:
    """WARNING when drawn objects found no clear place, or fewer than ``count`` were placed."""
    group = [d for d in draws if d["standing"] == standing]
    missed = [d for d in group if not d["placed"]]
    what = "standing" if standing else "moving"
    if missed:
        counts = Counter(
            d["kind"] if standing else f"{d['kind']} {_band(d['cruise'])}" for d in missed
        )
        log.warning(
            "%s: %d of %d drawn %s objects fitted nowhere and were drawn again: %s",
            path,
            len(missed),
            len(group),
            what,
            ", ".join(f"{name} x{n}" for name, n in sorted(counts.items())),
        )
    crowded = sum(d["overlapping"] for d in group)
    if crowded:
        log.warning(
            "%s: %d of %d %s objects found no place apart from the others and may overlap them",
            path,
            crowded,
            placed,
            what,
        )
    if placed < count:
        log.warning(
            "%s: placed %d of %d %s objects (the street is full)", path, placed, count, what
        )
