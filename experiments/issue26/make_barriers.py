"""Simulated drives with static barriers right beside the ego lane, at 2 Hz and 10 Hz (issue 26).

v4 flags 60 % of such barriers within 7 m on a 2 Hz drive, as it flags nuScenes' barriers and
parked cars (diag: experiments/issue26/logs/barriers_v4.txt). Everything but the rate, the
sweep (2 Hz keyframes are snapshots, as nuScenes' 20 Hz sweeps are) and the barriers is drawn
by ``randomized_config``.

    python experiments/issue26/make_barriers.py OUT [--part K/N]
"""

import sys
import time
from pathlib import Path

import numpy as np

from staticmap.config import write_config
from staticmap.datasets import write_semantic_kitti
from staticmap.simulation import randomized_config, simulate

TRAIN_2HZ = range(600, 614)
TRAIN_10HZ = range(620, 626)
EVAL = {
    "bar_eval_690": (690, 2.0, "hdl-32e"),
    "bar_eval_691": (691, 2.0, "hdl-64e"),
    "bar_eval_692": (692, 10.0, "hdl-64e"),
}


def config(seed: int, rate: float, model: str | None = None):
    rng = np.random.default_rng([seed, 26])
    sensor = {"sweep": "snapshot"} if rate < 5 else {}
    if model:
        sensor["model"] = model
    return randomized_config(
        seed,
        frames=40 if rate < 5 else 60,
        rate_hz=rate,
        speed=float(rng.uniform(3.0, 12.0)),
        sensor=sensor,
        world={
            "lane_barriers": int(rng.integers(6, 17)),
            "lane_parked_cars": int(rng.integers(2, 9)),
        },
    )


def jobs():
    out = [(f"bar2hz_{s}", config(s, 2.0)) for s in TRAIN_2HZ]
    out += [(f"bar10hz_{s}", config(s, 10.0)) for s in TRAIN_10HZ]
    out += [(name, config(seed, rate, model)) for name, (seed, rate, model) in EVAL.items()]
    return out


def simulate_jobs(root: Path, named_configs, argv: list[str], extra=lambda cfg: ()) -> None:
    """Simulate each (name, config) into ``root/name`` unless it is there; ``argv[3]`` = K/N
    takes every N-th job from the K-th (two processes share the work). One line a drive."""
    part, parts = (int(x) for x in (argv[3].split("/") if len(argv) > 3 else ("0", "1")))
    for i, (name, cfg) in enumerate(named_configs):
        if i % parts != part or (root / name / "simulation.yaml").exists():
            continue
        t = time.time()
        write_semantic_kitti(root / name, simulate(cfg), overwrite=True, progress=False)
        write_config(cfg, root / name / "simulation.yaml")
        print(
            name,
            cfg.sensor.model,
            cfg.rate_hz,
            round(cfg.speed, 1),
            *extra(cfg),
            round(time.time() - t),
            "s",
            flush=True,
        )


if __name__ == "__main__":
    simulate_jobs(Path(sys.argv[1]), jobs(), sys.argv)
