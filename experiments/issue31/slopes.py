"""RSS slopes of a bench_online JSON row over scans FIRST to the end: a line through every
scan's sample, and through the median of each 50 scans (the window's rebuilds make the samples
swing by hundreds of MB; the medians swing less).

    python experiments/issue31/slopes.py BENCH.json [FIRST]
"""

import json
import sys

import numpy as np


def slopes(series, first: int) -> tuple[float, float]:
    values = np.asarray(series[first - 1 :], float)
    scans = np.arange(first, first + len(values))
    every = np.polyfit(scans, values, 1)[0]
    blocks = len(values) // 50
    medians = [np.median(values[50 * b : 50 * b + 50]) for b in range(blocks)]
    centres = [scans[50 * b] + 25 for b in range(blocks)]
    return float(every), float(np.polyfit(centres, medians, 1)[0])


def main() -> None:
    rows = json.loads(open(sys.argv[1]).read())  # sequence name -> its row
    first = int(sys.argv[2]) if len(sys.argv) > 2 else 350
    for name, row in rows.items():
        online = row.get("online", row)
        print(name)
        for key in ("rss_series_mb", "rss_main_series_mb"):
            if key in online:
                every, median = slopes(online[key], first)
                print(f"{key}: from scan {first}: {every:.3f} MB a scan (every scan), "
                      f"{median:.3f} (50-scan medians)")


if __name__ == "__main__":
    main()
