"""The issue-26 fine-tune: the v4 default on real backgrounds with movers composited in, and real labels.

    python examples/train_composite.py --data-root DATA --sim-root SIM --shared ../shared/data --out RUN

Training sources (the held-out scene, nuscenes_0004, appears in none of them):
- composited KITTI-360 (``staticmap simulate --background``, poses from ``staticmap poses``), seeds 1-6;
- composited nuScenes 0001 and 0002 (their own poses), seeds 1-3 each;
- the real moving labels of nuScenes 0001 and 0002, listed twice (they are 80 windows of about 900);
- simulated sequences as the v4 recipe makes them (``examples/train_simulated.py``).
The composites leave out the object kinds ``bus`` and ``trailer``: the evaluation composite (seed
901) has them, unseen. Running the same command again resumes from ``RUN/last.pt``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

TRAIN_KINDS = "car,van,person,cyclist,fence,generic"
KITTI_SEEDS = range(1, 7)
NUSCENES_TRAIN = ("0001", "0002")
NUSCENES_SEEDS = range(1, 4)
SIM_SEQUENCES = ("train_100", "train_101", "rand_300", "rand_301", "random_200")


def training_paths(data_root: Path, sim_root: Path, shared: Path) -> list[str]:
    """Every training sequence, in the order the run used."""
    paths = [data_root / f"k360_c{seed}" for seed in KITTI_SEEDS]
    paths += [
        data_root / f"nus{scene}_c{seed}" for scene in NUSCENES_TRAIN for seed in NUSCENES_SEEDS
    ]
    paths += [shared / f"nuscenes_{scene}" for scene in NUSCENES_TRAIN] * 2
    paths += [sim_root / name for name in SIM_SEQUENCES]
    missing = [str(p) for p in paths if not Path(p).exists()]
    if missing:
        raise FileNotFoundError(
            f"training sequences missing (make them first): {', '.join(missing)}"
        )
    return [str(p) for p in paths]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--data-root", type=Path, required=True, help="folder of the composited sequences"
    )
    parser.add_argument(
        "--sim-root", type=Path, required=True, help="folder of the simulated sequences"
    )
    parser.add_argument(
        "--shared", type=Path, required=True, help="folder holding nuscenes_0001, nuscenes_0002"
    )
    parser.add_argument("--out", type=Path, required=True, help="run folder (last.pt, log.jsonl)")
    parser.add_argument("--steps", type=int, default=1200, help="OneCycle schedule length")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--init", default="default", help="weights to start from (v4: the default)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")

    from mambamos.training.train import TrainSettings, train

    data = training_paths(args.data_root, args.sim_root, args.shared)
    from staticmap.datasets import open_sequence

    windows = sum(len(open_sequence(path)) for path in data)
    settings = TrainSettings(
        data=data,
        out=str(args.out),
        preset="cpu",
        epochs=args.steps / windows,
        lr=args.lr,
        max_voxels=14000,
        save_every_s=120,
        threads=1,
        init=args.init,
        freeze_batch_norm=True,
        keep_fixed="head_window_context",
        window_augment={"single": 0.03},
    )
    logging.getLogger(__name__).info("last checkpoint: %s", train(settings))


if __name__ == "__main__":
    main()
