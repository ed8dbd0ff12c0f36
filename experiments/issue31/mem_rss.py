"""RSS and the sizes of the online mapper's per-voxel state every 50 scans (labeler none, sensor
side in this process, given poses): which part grows once the drive has covered its area.

    python experiments/issue31/mem_rss.py SEQ SCANS [--every 50]
"""

import argparse
import logging
import os

import numpy as np

import staticmap
from staticmap.pipeline.online_config import OnlineConfig

logger = logging.getLogger("mem_rss")


def rss_mb() -> float:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def paged_mb(mapper) -> float:
    """Bytes of the resident pages of every PagedArray of the integrator, MB."""
    integrator = mapper.integrator
    arrays = [integrator.voxel_keys, integrator.cap.point_count, integrator.cap.used]
    arrays += integrator.flags.all_pages()
    guard = integrator.guard
    arrays += [guard._hit_scans, guard._first_scan, guard._last_scan]
    total = 0
    for paged in arrays:
        resident = int((paged._slot >= 0).sum())
        total += resident * paged.page * paged.dtype.itemsize
    return total / 1e6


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
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    seq = staticmap.open_sequence(args.sequence)
    config = OnlineConfig(labeler={"name": "none"}, online={"sensor_process": False})
    mapper = staticmap.OnlineMapper(config, weights=None)
    rows = []
    for i in range(args.scans):
        scan = seq[i]
        mapper.add(scan.points, timestamp=scan.timestamp, intensity=scan.intensity,
                   pose=seq.poses[i])
        if (i + 1) % args.every == 0:
            space = mapper.space
            row = (i + 1, rss_mb(), len(mapper.integrator.index), len(space.ids), space.tracked,
                   window_mb(space), paged_mb(mapper), index_mb(mapper.integrator.index),
                   index_mb(mapper.integrator.guard.cells))
            rows.append(row)
            logger.info("%d RSS %.0f MB voxels %d window %d occupied %d tracked %.1f MB "
                        "pages %.1f MB index %.1f MB guard cells %.1f MB", *row)
    rows = np.array(rows)
    late = rows[rows[:, 0] >= 350]
    if len(late) > 1:
        slope = np.polyfit(late[:, 0], late[:, 1], 1)[0]
        logger.info("RSS slope from scan 350: %.3f MB a scan", slope)
    mapper.cleanup()  # no close(): its final pass is not what this measures


if __name__ == "__main__":
    main()
