"""SA / DA / AA of the online static map as it stands after the last scan (no close): the
window's decisions, scored point by point against the ground-truth moving labels.

    python experiments/issue31/online_quality.py SEQ [--labeler oracle|none] [--every 20]
        [--scans N]
"""

import argparse
import logging

import numpy as np

import staticmap
from staticmap.pipeline.online_config import OnlineConfig

logger = logging.getLogger("online_quality")


def scores(mapper) -> dict:
    kept_static = static = kept_moving = moving = 0
    for chunk in mapper._decided().chunks():
        truth = np.asarray(chunk.moving_gt, bool)
        kept = ~np.asarray(chunk.moving, bool)
        static += int((~truth).sum())
        kept_static += int((kept & ~truth).sum())
        moving += int(truth.sum())
        kept_moving += int((kept & truth).sum())
    sa = 100.0 * kept_static / max(static, 1)
    da = 100.0 * (moving - kept_moving) / max(moving, 1)
    return {"SA": round(sa, 2), "DA": round(da, 2), "AA": round(float(np.sqrt(sa * da)), 2),
            "static_kept": kept_static, "moving_kept": kept_moving}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("sequence")
    parser.add_argument("--labeler", default="oracle")
    parser.add_argument("--every", type=int, default=20)
    parser.add_argument("--scans", type=int, default=None, help="the first SCANS only")
    parser.add_argument("--foreground", action="store_true", help="windows built in add()")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    seq = staticmap.open_sequence(args.sequence)
    config = OnlineConfig(labeler={"name": args.labeler},
                          online={"sensor_process": False, "final_pass": False,
                                  "background": not args.foreground})
    with staticmap.OnlineMapper(config, weights=None) as mapper:
        count = len(seq) if args.scans is None else min(args.scans, len(seq))
        for i in range(count):
            scan = seq[i]
            mapper.add(scan.points, timestamp=scan.timestamp, intensity=scan.intensity,
                       pose=seq.poses[i], labels=scan.labels)
            if (i + 1) % args.every == 0 or i + 1 == count:
                logger.info("%d %s", i + 1, scores(mapper))
        mapper.close()


if __name__ == "__main__":
    main()
