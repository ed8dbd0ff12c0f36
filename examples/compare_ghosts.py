"""How many ghost points each stage removes: raw accumulation vs free space vs MOS vs both.

The same as the CLI, per labeler:
    staticmap build data/sim --out data/map_none --labeler none --poses ground-truth
    staticmap compare data/map_none/raw_map.ply data/map_none/static_map.ply --gt data/sim
Run: python examples/compare_ghosts.py [SEQUENCE_FOLDER]
Without a folder it simulates a short 32-beam drive. The oracle labeler stands in for MambaMOS
until its default weights ship.
"""

import sys
from pathlib import Path

import numpy as np

import staticmap
from staticmap.compare import compare_maps
from staticmap.io.ply import read_ply
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.report import format_table

folder = Path(sys.argv[1]) if len(sys.argv) > 1 else None
if folder is None:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate

    folder = Path("data/example_compare_sim")
    config = SimulationConfig(frames=40, seed=3, standstill=0.0)
    config.sensor.beams, config.sensor.columns = 32, 512
    write_semantic_kitti(folder, simulate(config), overwrite=True)
sequence = staticmap.open_sequence(folder)

runs = {
    "free space only": ("none", True, True),
    "MOS only (oracle)": ("oracle", True, False),
    "both (oracle)": ("oracle", True, True),
}
reports = {}
for name, (labeler, use_mos, use_free_space) in runs.items():
    settings = BuildConfig.model_validate(
        {
            "labeler": {"name": labeler},
            "poses": {"source": "ground-truth"},
            "integrator": {"use_mos": use_mos, "use_free_space": use_free_space},
            "output": {"picture": False, "labels": False},
        }
    )
    out = Path("data/example_compare") / labeler / str(use_free_space)
    reports[name] = build_static_map(sequence, settings, out, progress=False)
print(format_table(reports))

# Any two maps can be compared afterwards, e.g. the raw and the clean map of the last run.
maps = {}
for which in ("raw_map", "static_map"):
    columns = read_ply(out / f"{which}.ply")
    maps[which] = np.stack([columns["x"], columns["y"], columns["z"]], axis=1)
scores = compare_maps(maps, sequence, sequence.poses)
for which, score in scores.items():
    print(
        f"{which}: {score['points']:,} points, ghosts {score['ghosts_after']:,} "
        f"of {score['ghosts_before']:,}, SA {score['SA']:.2f}"
    )
