"""Simulate a short drive, write it as SemanticKITTI, read it back and summarise it.

The same as the CLI:
    staticmap simulate data/sim --frames 50 --seed 0 --preview
    staticmap info data/sim
Run: python examples/simulate_and_inspect.py [OUT]
"""

import sys
from pathlib import Path

import numpy as np

import staticmap
from mambamos.labels import is_moving
from staticmap.datasets import write_semantic_kitti
from staticmap.info import sequence_info
from staticmap.simulation import SimulationConfig, simulate
from staticmap.topdown import accumulate, plot_topdown

if len(sys.argv) > 1 and sys.argv[1].startswith("-"):  # --help, -h: not an output folder
    sys.exit(__doc__)
out = Path(sys.argv[1] if len(sys.argv) > 1 else "data/example_sim")
config = SimulationConfig(frames=50, seed=0)
config.sensor.beams = 32  # an HDL-32E-like sensor
sequence = simulate(config)
write_semantic_kitti(out, sequence, overwrite=True)

# Any supported layout opens the same way; the reader is chosen from the path.
loaded = staticmap.open_sequence(out)
scan = loaded[10]
print(
    f"{loaded.format}: {len(loaded)} scans, scan 10 has {len(scan)} points, "
    f"{int(is_moving(scan.labels).sum())} of them moving"
)
print("pose error after the round trip:", float(np.abs(loaded.poses - sequence.poses).max()))

summary = sequence_info(loaded, progress=False)
print(f"moving fraction {100 * summary['moving_fraction']:.2f} %")

points, moving = accumulate(loaded, step=2, every_nth_point=2)
plot_topdown(points, moving, out / "topdown.png", "accumulated scans", loaded.poses[:, :3, 3])
print("wrote", out / "topdown.png")
