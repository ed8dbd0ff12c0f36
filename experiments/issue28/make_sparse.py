"""Simulated VLP-16 and HDL-32 drives at 2 Hz on hilly streets, with movers (issue 28, ft7).

The v4 network recalls 75.8 % of the moving points of compare_removal's ``vlp16-hilly-2hz``
(92.4 % on ``hdl32-hilly-2hz``): 16 beams 4 m apart leave few points on a mover and little
overlap between scans. These drives are training data for that case: the sensor model, the
rate (2 Hz), the sweep (snapshots, as make_barriers.py does for 2 Hz) and a hilly relief
(1-4) are fixed, traffic is drawn by ``randomized_config`` with at least a few movers of each
kind. Seeds 700-713: none of the benchmark drives' (31-36), the barrier drives' (600-692) or
the evaluation seeds' (41, 42, 100-107, 900, 901).

    python experiments/issue28/make_sparse.py OUT [--part K/N]
    python experiments/issue28/make_sparse.py OUT --benchmark   # compare_removal's sparse drives
"""

import sys
import time
from pathlib import Path

import numpy as np

from staticmap.simulation import randomized_config

VLP16_2HZ = range(700, 708)
HDL32_2HZ = range(708, 712)
BENCHMARK = ("vlp16-hilly-2hz", "hdl32-hilly-2hz", "vlp16-hilly-10hz")


def config(seed: int, model: str, rate: float = 2.0):
    rng = np.random.default_rng([seed, 28])
    return randomized_config(
        seed,
        frames=40,
        rate_hz=rate,
        speed=float(rng.uniform(3.0, 12.0)),
        sensor={"model": model, "sweep": "snapshot", "columns": int(rng.choice([1024, 2048]))},
        world={"relief": float(rng.uniform(1.0, 4.0))},
        traffic={
            "moving_cars": int(rng.integers(4, 16)),
            "pedestrians": int(rng.integers(6, 25)),
            "cyclists": int(rng.integers(2, 9)),
        },
    )


def jobs():
    out = [(f"vlp16_2hz_{s}", config(s, "vlp-16")) for s in VLP16_2HZ]
    return out + [(f"hdl32_2hz_{s}", config(s, "hdl-32e")) for s in HDL32_2HZ]


def benchmark(root: Path) -> None:
    """compare_removal's sparse drives (60 frames), as its --out would hold them."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from _sequences import drive, ensure_sequence
    from compare_removal import SEQUENCES

    for name in BENCHMARK:
        t = time.time()
        ensure_sequence(root / name, drive(60, columns=1024, **SEQUENCES[name][1]))
        print(name, round(time.time() - t), "s", flush=True)


if __name__ == "__main__":
    root = Path(sys.argv[1])
    if "--benchmark" in sys.argv:
        benchmark(root)
        sys.exit()
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "issue26"))
    from make_barriers import simulate_jobs

    simulate_jobs(root, jobs(), sys.argv, extra=lambda cfg: (round(cfg.world.relief, 1),))
