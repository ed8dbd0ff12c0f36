"""RSS and the sizes of the online mapper's per-voxel state every 50 scans (labeler none, sensor
side in this process, given poses): which part grows once the drive has covered its area.

    python experiments/issue31/mem_rss.py SEQ SCANS [--every 50] [--labeler mambamos]
        [--json FILE]
"""

import argparse
import json
import logging
import os
from pathlib import Path

import numpy as np

import staticmap
from staticmap.pipeline.online_config import OnlineConfig

logger = logging.getLogger("mem_rss")


def rss_mb(pid: int | str = "self") -> float:
    try:
        with open(f"/proc/{pid}/statm") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except FileNotFoundError:  # a child that ended
        return 0.0


def children_mb() -> float:
    """Resident MB of this process's children (the sensor and network processes)."""
    total = 0.0
    for task in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{task}/children") as handle:
            total += sum(rss_mb(child) for child in handle.read().split())
    return total


def paged(mapper) -> dict:
    """MB of the resident pages of each PagedArray of the integrator, by name."""
    integrator = mapper.integrator
    arrays = [integrator.voxel_keys, integrator.cap.point_count, integrator.cap.used]
    arrays += integrator.flags.all_pages()
    guard = integrator.guard
    arrays += [guard._hit_scans, guard._first_scan, guard._last_scan]
    return {
        a.name: int((a._slot >= 0).sum()) * a.page * a.dtype.itemsize / 1e6 for a in arrays
    }


def paged_mb(mapper) -> float:
    return sum(paged(mapper).values())


def index_mb(index) -> float:
    total = 0
    for area in index._areas.values():
        total += area._keys.nbytes + area._ids.nbytes
        total += area._delta_keys.nbytes + area._delta_ids.nbytes
    return total / 1e6


def window_mb(space) -> float:
    if space.space is None:
        return 0.0
    fs = space.space
    arrays = [space.ids, fs.occupied, fs.tracked, fs.free_scans, fs.ground, fs._state, fs._found]
    arrays += [getattr(fs, "held_out_scans", None), fs.blocks.word_starts, fs.blocks.grid]
    return sum(a.nbytes for a in arrays if a is not None) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("sequence")
    parser.add_argument("scans", type=int)
    parser.add_argument("--every", type=int, default=50)
    parser.add_argument("--labeler", default="none", help="none, or mambamos (its process)")
    parser.add_argument("--json", default=None, help="every scan's RSS, main and children")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    seq = staticmap.open_sequence(args.sequence)
    network = args.labeler == "mambamos"
    config = OnlineConfig(labeler={"name": args.labeler}, online={"sensor_process": network})
    mapper = staticmap.OnlineMapper(config, weights="default" if network else None)
    mapper.ready()
    rows, main_series, child_series = [], [], []
    for i in range(args.scans):
        scan = seq[i]
        mapper.add(scan.points, timestamp=scan.timestamp, intensity=scan.intensity,
                   pose=seq.poses[i])
        main_series.append(rss_mb())
        child_series.append(children_mb())
        if (i + 1) % args.every == 0:
            space = mapper.space
            row = (i + 1, rss_mb(), len(mapper.integrator.index), len(space.ids), space.tracked,
                   window_mb(space), paged_mb(mapper), index_mb(mapper.integrator.index),
                   index_mb(mapper.integrator.guard.cells))
            rows.append(row)
            logger.info("%d RSS %.0f MB voxels %d window %d occupied %d tracked %.1f MB "
                        "pages %.1f MB index %.1f MB guard cells %.1f MB", *row)
    logger.info("pages at the end, MB: %s", {k: round(v, 1) for k, v in paged(mapper).items()})
    for name, series in (("main", main_series), ("children", child_series)):
        late = np.asarray(series[349:])
        if len(late) > 2:
            slope = np.polyfit(np.arange(len(late)), late, 1)[0]
            logger.info("%s RSS slope from scan 350: %.3f MB a scan", name, slope)
    if args.json:
        Path(args.json).write_text(json.dumps({"main": main_series, "children": child_series}))
    mapper.cleanup()  # no close(): its final pass is not what this measures


if __name__ == "__main__":
    main()
