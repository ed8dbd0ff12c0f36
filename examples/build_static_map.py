"""From a sequence folder to a clean static map (PLY) and the ghost table, in Python.

The same as the CLI:
    staticmap simulate data/sim --frames 40 --seed 3
    staticmap build data/sim --out data/sim_map --labeler oracle --poses ground-truth
Run: python examples/build_static_map.py [SEQUENCE_FOLDER] [OUT] [LABELER]
Without a folder it simulates a short 32-beam drive first. LABELER is oracle (ground-truth
labels, the default here), none (free-space evidence only) or mambamos (the shipped default weights).
"""

import sys
from pathlib import Path

import staticmap
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.report import format_table

sequence_folder = Path(sys.argv[1]) if len(sys.argv) > 1 else None
out = Path(sys.argv[2] if len(sys.argv) > 2 else "data/example_map")
labeler = sys.argv[3] if len(sys.argv) > 3 else "oracle"

if sequence_folder is None:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate

    sequence_folder = Path("data/example_build_sim")
    config = SimulationConfig(frames=40, seed=3, standstill=0.0)
    config.sensor.beams, config.sensor.columns = 32, 512
    write_semantic_kitti(sequence_folder, simulate(config), overwrite=True)

sequence = staticmap.open_sequence(sequence_folder)
settings = BuildConfig.model_validate(
    {
        "labeler": {"name": labeler},
        "poses": {"source": "ground-truth" if sequence.poses is not None else "smoothed"},
        "integrator": {
            "voxel_size": 0.1
        },  # any section of `staticmap build --config` YAML, as a dict
    }
)
report = build_static_map(sequence, settings, out)
print(format_table({f"{labeler} labeler": report}))
print(f"clean map: {out / 'static_map.ply'} ({report['static_points']:,} points)")
