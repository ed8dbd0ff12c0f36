"""The issue-26 fine-tune: the v4 default on real backgrounds with movers composited in, and real labels.

    python examples/train_composite.py --data-root DATA --sim-root SIM --shared ../shared/data --out RUN
        [--recipe ft3|ft4|ft5|ft6|ft7|ft8] [--barrier-root BARRIERS] [--sparse-root SPARSE] [--steps N]
        [--lr LR] [--block-lr-scale S] [--init WEIGHTS] [--ego auto|box|off|none]

Training sources (the held-out scene, nuscenes_0004, appears in none of them):
- composited KITTI-360 (``staticmap simulate --background``, poses from ``staticmap poses``);
- composited nuScenes 0001 and 0002 (their own poses);
- the real moving labels of nuScenes 0001 and 0002, listed twice (they are 80 windows of about 900);
- simulated sequences as the v4 recipe makes them (``examples/train_simulated.py``).
The composites leave out the object kinds ``bus`` and ``trailer``: the evaluation composite (seed
901) has them, unseen. Recipes: ``ft3`` (the first run: KITTI-360 seeds 1-6, nuScenes seeds 1-3,
``experiments/issue26/make_comp.sh``) and ``ft4`` (KITTI-360 seeds 11-22 and 31-40 with cars and vans
only, nuScenes seeds 11-14, ``experiments/issue26/make_comp2.sh``) and ``ft5`` (a quarter of ft4's
composites and the drives of ``experiments/issue26/make_barriers.py``: static barriers beside the
ego lane at 2 and 10 Hz) and ``ft6`` (from ft5, trained with keyframe windows voxelized by scan
as prediction now does; half the 2 Hz barrier drives, the simulated drives twice) and ``ft7``
(issue 28: ft6's data from v4, not ft5, plus the 2 Hz VLP-16 (twice) and HDL-32 hilly drives of
``experiments/issue28/make_sparse.py``, ``--sparse-root``) and ``ft8`` (from v4: composites of the
fixed composition, ``experiments/issue26/make_comp3.sh``, which hold fast cars and vans, with ft6's
barrier drives and the simulated drives twice). ``ft4``-``ft8`` read every training
scan through the sensor-frame crop of ``mambamos predict`` (``--ego``, default ``auto`` for ft4 and
``none`` for ft3, which trained on every return). Running the same command again resumes from
``RUN/last.pt``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

TRAIN_KINDS = "car,van,person,cyclist,fence,generic"
NUSCENES_TRAIN = ("0001", "0002")


def _composites(kitti: list[str], nuscenes_seeds: range) -> list[str]:
    return kitti + [f"nus{scene}_c{seed}" for scene in NUSCENES_TRAIN for seed in nuscenes_seeds]


RECIPES = {  # the composited sequences (folders of --data-root) of each run
    "ft3": _composites([f"k360_c{seed}" for seed in range(1, 7)], range(1, 4)),
    "ft4": _composites(
        [f"k360_c{seed}" for seed in range(11, 23)]
        + [f"k360_cars{seed}" for seed in range(31, 41)],
        range(11, 15),
    ),
    # ft5: a quarter of ft4's composites beside the barrier drives (--barrier-root)
    "ft5": _composites([f"k360_c{seed}" for seed in range(11, 17)], range(11, 12)),
    # ft6: ft5's composites; half the 2 Hz barrier drives, the simulated drives twice (below)
    "ft6": _composites([f"k360_c{seed}" for seed in range(11, 17)], range(11, 12)),
    # ft7: ft6's data (run from v4: --init default) and the sparse 2 Hz drives (below)
    "ft7": _composites([f"k360_c{seed}" for seed in range(11, 17)], range(11, 12)),
    # ft8: the fixed composition (each object drawn once; fast movers placed), make_comp3.sh
    "ft8": [f"k360_f{seed}" for seed in range(41, 57)]
    + [f"nus{scene}_f{seed}" for scene in NUSCENES_TRAIN for seed in range(41, 44)],
}
SIM_SEQUENCES = ("train_100", "train_101", "rand_300", "rand_301", "random_200")
# experiments/issue26/make_barriers.py: static barriers beside the ego lane at 2 and 10 Hz
BARRIER_SEQUENCES = tuple(f"bar2hz_{seed}" for seed in range(600, 614)) + tuple(
    f"bar10hz_{seed}" for seed in range(620, 626)
)
# ft6: ft5 cost 10 Hz recall on the unseen simulated seeds (eval_900 IoU 95.4 -> 84.9), so fewer
# 2 Hz barrier windows and the simulated drives of the v4 recipe listed twice
BARRIER_SEQUENCES_FT6 = tuple(f"bar2hz_{seed}" for seed in range(600, 607)) + tuple(
    f"bar10hz_{seed}" for seed in range(620, 626)
)
# ft7: v4 recalls 75.8 % of the movers of compare_removal's vlp16-hilly-2hz (92.4 % at 32 beams):
# 2 Hz VLP-16 drives listed twice, HDL-32 ones once (experiments/issue28/make_sparse.py)
SPARSE_SEQUENCES_FT7 = tuple(f"vlp16_2hz_{seed}" for seed in range(700, 708)) * 2 + tuple(
    f"hdl32_2hz_{seed}" for seed in range(708, 712)
)


def training_paths(
    data_root: Path,
    sim_root: Path,
    shared: Path,
    recipe: str = "ft3",
    barrier_root: Path | None = None,
    sparse_root: Path | None = None,
) -> list[str]:
    """Every training sequence, in the order the run used."""
    paths = [data_root / name for name in RECIPES[recipe]]
    paths += [shared / f"nuscenes_{scene}" for scene in NUSCENES_TRAIN] * 2
    paths += [sim_root / name for name in SIM_SEQUENCES] * (
        2 if recipe in ("ft6", "ft7", "ft8") else 1
    )
    if recipe in ("ft5", "ft6", "ft7", "ft8"):
        if barrier_root is None:
            raise ValueError(
                f"recipe {recipe} needs --barrier-root (experiments/issue26/make_barriers.py)"
            )
        barriers = BARRIER_SEQUENCES if recipe == "ft5" else BARRIER_SEQUENCES_FT6
        paths += [barrier_root / name for name in barriers]
    if recipe == "ft7":
        if sparse_root is None:
            raise ValueError("recipe ft7 needs --sparse-root (experiments/issue28/make_sparse.py)")
        paths += [sparse_root / name for name in SPARSE_SEQUENCES_FT7]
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
    parser.add_argument(
        "--barrier-root", type=Path, help="folder of the barrier drives (recipes ft5-ft8)"
    )
    parser.add_argument(
        "--sparse-root", type=Path, help="folder of the sparse 2 Hz drives (recipe ft7)"
    )
    parser.add_argument("--out", type=Path, required=True, help="run folder (last.pt, log.jsonl)")
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="ft3", help="which composites")
    parser.add_argument("--steps", type=int, default=1200, help="OneCycle schedule length")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument(
        "--block-lr-scale",
        type=float,
        default=0.1,
        help="learning rate of the Mamba blocks (96 %% of the weights) relative to --lr",
    )
    parser.add_argument("--init", default="default", help="weights to start from (v4: the default)")
    parser.add_argument(
        "--ego",
        choices=("auto", "box", "off", "none"),
        help="sensor-frame crop of every training scan (none: every return; default: auto, "
        "none for ft3)",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")

    from mambamos.training.train import TrainSettings, train

    ego = args.ego or ("none" if args.recipe == "ft3" else "auto")
    data = training_paths(
        args.data_root,
        args.sim_root,
        args.shared,
        args.recipe,
        args.barrier_root,
        args.sparse_root,
    )
    from staticmap.datasets import open_sequence

    windows = sum(len(open_sequence(path)) for path in data)
    settings = TrainSettings(
        data=data,
        out=str(args.out),
        preset="cpu",
        epochs=args.steps / windows,
        lr=args.lr,
        block_lr_scale=args.block_lr_scale,
        max_voxels=14000,
        save_every_s=120,
        threads=1,
        init=args.init,
        freeze_batch_norm=True,
        keep_fixed="head_window_context",
        window_augment={"single": 0.03},
        ego_crop=None if ego == "none" else ego,
    )
    logging.getLogger(__name__).info("last checkpoint: %s", train(settings))


if __name__ == "__main__":
    main()
