import sys, time, logging
from pathlib import Path
REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "examples"))
import train_simulated as ts
from staticmap.config import write_config
from staticmap.datasets import write_semantic_kitti
from staticmap.simulation import SimulationConfig, simulate, randomized_config
# Usage: python experiments/issue26/make_sim.py [OUT] (default: ../runs26/sim beside the repository)
root = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO.parent / "runs26" / "sim"
specs = {n: (s, o) for n, s, o in ts.TRAIN_SEQUENCES + ts.EVAL_SEQUENCES}
todo = [("eval_900", SimulationConfig(frames=100, seed=900, **specs["eval_900"][1])),
        ("eval_901", SimulationConfig(frames=100, seed=901, **specs["eval_901"][1])),
        ("train_100", SimulationConfig(frames=80, seed=100, **specs["train_100"][1])),
        ("train_101", SimulationConfig(frames=80, seed=101, **specs["train_101"][1])),
        ("rand_300", randomized_config(300, frames=80, sensor={"model": "hdl-64e"}, traffic={"generic_movers": 0}, world={"static_generic": 0})),
        ("rand_301", randomized_config(301, frames=80, sensor={"model": "hdl-32e"}, traffic={"generic_movers": 0}, world={"static_generic": 0})),
        ("random_200", SimulationConfig(frames=80, seed=200, **ts.randomized_overrides(200)))]
for name, cfg in todo:
    out = root / name
    if (out / "simulation.yaml").exists():
        continue
    t = time.time()
    write_semantic_kitti(out, simulate(cfg), overwrite=True, progress=False)
    write_config(cfg, out / "simulation.yaml")
    print(name, round(time.time() - t), "s", flush=True)
