"""A static map that grows scan by scan: ``staticmap.OnlineMapper`` in Python.

The same as the CLI:
    staticmap stream SEQUENCE --out data/online_map --rate 0 --snapshot-every 20
Run: python examples/online_mapper.py [SEQUENCE] [OUT]
Without a sequence it simulates a short 32-beam drive in memory. Each scan goes in with its
time and intensity only (no pose: KISS-ICP registers it, in a process of its own); the mapper
returns its pose at once and the moving points of the scans whose MambaMOS window is in (a
window every 8th scan by default, every 4th here, predicted in a process beside the caller).
"""

import sys
from pathlib import Path

import numpy as np

import staticmap

out = Path(sys.argv[2] if len(sys.argv) > 2 else "data/online_map")
if len(sys.argv) > 1 and sys.argv[1]:
    sequence = staticmap.open_sequence(sys.argv[1])
else:
    from staticmap.simulation import SimulationConfig, simulate

    config = SimulationConfig(frames=40, seed=3, standstill=0.0)
    config.sensor.beams, config.sensor.columns = 32, 512
    sequence = simulate(config)

settings = staticmap.OnlineConfig.model_validate({"labeler": {"stride": 4}})
with staticmap.OnlineMapper(settings, weights="default") as mapper:
    mapper.ready()  # the network's process has loaded the weights (a few seconds)
    for k in range(len(sequence)):
        scan = sequence[k]
        result = mapper.add(scan.points, timestamp=scan.timestamp, intensity=scan.intensity)
        for index, moving in result.labels.items():  # the scans settled by this call
            print(f"scan {index}: {int(moving.sum())} of {len(moving)} points moving")
        if (k + 1) % 10 == 0:
            static, raw = mapper.static_map(), mapper.raw_map()
            print(f"after {k + 1} scans: static map {len(static):,} of {len(raw):,} points")
        x, y = result.pose[:2, 3]
        print(f"scan {k}: at x {x:.1f} y {y:.1f} m, add() took {result.seconds:.2f} s")
    mapper.close()  # the last window; refined poses, the drive's settings, every scan cast again
    report = mapper.save(out, overwrite=True)  # the files of `staticmap build`, atomically
latency = report["online"]["latency"]
print(f"latency p50 {latency['p50_s']:.2f} s, p95 {latency['p95_s']:.2f} s")
print(f"static map: {report['static_points']:,} of {report['raw_points']:,} points; wrote {out}")
print("map frame origin:", np.round(report["map_origin"], 3))
