"""How the shipped default weights were made: the ``cpu`` preset trained on simulated sequences.

    python examples/train_simulated.py data/sim            # simulate, then train (hours on 2 cores)
    python examples/train_simulated.py data/sim --recipe official   # the first default weights' recipe
    python examples/train_simulated.py data/sim --only-data
    python examples/train_simulated.py data/sim --plot runs/sim/log.jsonl docs/images/loss_curve.png

Training sequences use seeds 100-105 with mixed sensors and traffic; the evaluation sequences
(seeds 900 and 901) are never used for training. Afterwards:

    mambamos eval --weights runs/sim/last.pt --data data/sim/eval_900
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

# (name, seed, overrides of staticmap.simulation.SimulationConfig)
TRAIN_SEQUENCES = [
    ("train_100", 100, {"sensor": {"beams": 64}}),
    ("train_101", 101, {"sensor": {"beams": 32}, "traffic": {"pedestrians": 30, "cyclists": 8}}),
    ("train_102", 102, {"sensor": {"beams": 64}, "speed": 12.0, "traffic": {"moving_cars": 16}}),
    ("train_103", 103, {"sensor": {"beams": 32}, "speed": 5.0, "traffic": {"pedestrians": 24}}),
    ("train_104", 104, {"sensor": {"beams": 64}, "traffic": {"cyclists": 10, "stop_and_go": 0.6}}),
    (
        "train_105",
        105,
        {"sensor": {"beams": 32}, "speed": 10.0, "traffic": {"moving_cars": 14, "pedestrians": 20}},
    ),
]
EVAL_SEQUENCES = [
    ("eval_900", 900, {"sensor": {"beams": 64}}),
    ("eval_901", 901, {"sensor": {"beams": 32}}),
    # Sensors no training sequence has: a VLP-16 mounted high, and 128 beams.
    ("eval_902", 902, {"sensor": {"model": "vlp-16", "height": 2.3}}),
    ("eval_903", 903, {"sensor": {"model": "os1-128"}}),
]
TRAIN_FRAMES, EVAL_FRAMES = 150, 100
# The motion recipe (the default weights of 2026-12-16 on) adds two kinds of sequences:
# - "random": the first simulator's knobs drawn at random (``randomized_overrides``);
# - "real": ``staticmap.simulation.randomized_config`` (sensor models, raw sweeps, porous
#   vegetation, glass, wires, mixed pixels, self-returns, clutter, static movables in the lanes).
# The OS1-128 sensor and the generic moving/static shapes are never drawn: they stay unseen for the
# evaluation (eval_903 and the new-shape tests).
RANDOM_SEEDS = (200, 201, 202, 204)
REAL_SEEDS = range(300, 308)
REAL_MODELS = ("hdl-64e", "hdl-32e", "vlp-16", "os1-64")
REAL_FRAMES = 120


def randomized_overrides(seed: int) -> dict:
    """SimulationConfig overrides drawn from ``seed``: what carries no motion information varies."""
    import numpy as np

    rng = np.random.default_rng(seed)
    return {
        "rate_hz": float(rng.choice([10.0, 10.0, 12.5, 20.0])),
        "speed": float(rng.uniform(3.0, 15.0)),
        "sensor": {
            "beams": int(rng.choice([32, 40, 48, 64, 64])),
            "columns": int(rng.choice([512, 1024, 1024, 2048])),
            "height": float(rng.uniform(1.4, 2.5)),
            "range_noise": float(rng.uniform(0.01, 0.04)),
            "dropout": float(rng.uniform(0.0, 0.1)),
        },
        "world": {
            "block_width": float(rng.uniform(60, 140)),
            "block_height": float(rng.uniform(45, 100)),
            "relief": float(rng.uniform(0.3, 1.5)),
            "parked_cars": int(rng.integers(10, 60)),
            "standing_people": int(rng.integers(0, 30)),
        },
        "traffic": {
            "moving_cars": int(rng.integers(0, 20)),
            "pedestrians": int(rng.integers(0, 30)),
            "cyclists": int(rng.integers(0, 10)),
            "stop_and_go": float(rng.uniform(0.0, 0.7)),
        },
    }


def motion_configs() -> list[tuple[str, object]]:
    """(name, SimulationConfig) of the sequences the motion recipe adds."""
    from staticmap.simulation import SimulationConfig, randomized_config

    configs = [
        (
            f"random_{seed}",
            SimulationConfig(frames=TRAIN_FRAMES, seed=seed, **randomized_overrides(seed)),
        )
        for seed in RANDOM_SEEDS
    ]
    configs += [
        (
            f"rand_{seed}",
            randomized_config(
                seed,
                frames=REAL_FRAMES,
                sensor={"model": REAL_MODELS[seed % len(REAL_MODELS)]},
                traffic={"generic_movers": 0},
                world={"static_generic": 0},
            ),
        )
        for seed in REAL_SEEDS
    ]
    return configs


def make_data(
    root: Path, overwrite: bool = False, recipe: str = "motion"
) -> tuple[list[Path], list[Path]]:
    """Simulate the training and evaluation sequences under ``root`` (SemanticKITTI layout);
    ``recipe`` "official" is the six sequences of the first weights, "motion" adds the randomized ones."""
    from staticmap.config import write_config
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate

    def build(configs):
        paths = []
        for name, settings in configs:
            out = root / name
            paths.append(out)
            # simulation.yaml is written last: a folder without it is an interrupted run.
            if (out / "simulation.yaml").exists() and not overwrite:
                continue
            write_semantic_kitti(out, simulate(settings), overwrite=True)
            write_config(settings, out / "simulation.yaml")
        return paths

    def plain(specs, frames):
        return [
            (name, SimulationConfig(frames=frames, seed=seed, **overrides))
            for name, seed, overrides in specs
        ]

    train = plain(TRAIN_SEQUENCES, TRAIN_FRAMES) + (motion_configs() if recipe == "motion" else [])
    return build(train), build(plain(EVAL_SEQUENCES, EVAL_FRAMES))


def plot_loss_curve(log_path: Path, png: Path, smooth: int = 25) -> None:
    """Loss (total, CE, Lovasz; running mean over ``smooth`` steps) and learning rate per step."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    records = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    step = np.array([r["step"] for r in records])
    kernel = np.ones(smooth) / smooth
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, height_ratios=[3, 1])
    for key, color in (("loss", "black"), ("ce", "tab:blue"), ("lovasz", "tab:orange")):
        values = np.array([r[key] for r in records])
        top.plot(step, values, color=color, alpha=0.15, linewidth=0.8)
        if len(values) >= smooth:
            top.plot(
                step[smooth - 1 :],
                np.convolve(values, kernel, mode="valid"),
                color=color,
                label=key,
            )
    top.set_ylabel(f"loss (running mean of {smooth})")
    top.legend()
    top.grid(alpha=0.3)
    top.set_title(f"MambaMOS cpu preset on simulated sequences ({len(records)} steps)")
    bottom.plot(step, [r["lr"] for r in records], color="tab:green")
    bottom.set_ylabel("base lr")
    bottom.set_xlabel("step (one 8-scan window)")
    bottom.grid(alpha=0.3)
    figure.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(png, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("root", type=Path, help="where the simulated sequences go")
    parser.add_argument("--run", type=Path, default=Path("runs/sim"), help="checkpoints and log")
    parser.add_argument(
        "--recipe",
        choices=["motion", "official"],
        default="motion",
        help="motion: randomized sequences and window transforms (mambamos.training.window_augment), "
        "fine-tuned from --init; official: the first default weights' recipe",
    )
    parser.add_argument(
        "--epochs",
        type=float,
        default=None,
        help="default: 1.7 (official, 1530 steps), 1.0 (motion)",
    )
    parser.add_argument(
        "--init", default="default", help="motion recipe: start from these weights ('' for none)"
    )
    parser.add_argument(
        "--lr", type=float, default=None, help="base lr (official 3e-3, motion 2e-3)"
    )
    parser.add_argument("--only-data", action="store_true")
    parser.add_argument(
        "--plot", nargs=2, type=Path, metavar=("LOG", "PNG"), help="only plot a log.jsonl"
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    if args.plot:
        plot_loss_curve(*args.plot)
        return
    train, _ = make_data(args.root, recipe=args.recipe)
    if args.only_data:
        return
    from mambamos.training.train import TrainSettings
    from mambamos.training.train import train as run_training

    # One window per step, sphere crop to at most 14000 voxels (0.25 m), blocks at 0.1x lr, one
    # CPU thread (two were 10-20x slower on a busy 2-core machine).
    motion = args.recipe == "motion"
    run_training(
        TrainSettings(
            data=[str(p) for p in train],
            preset="cpu",
            out=str(args.run),
            batch_size=1,
            epochs=args.epochs if args.epochs is not None else (1.0 if motion else 1.7),
            lr=args.lr if args.lr is not None else (2e-3 if motion else 3e-3),
            max_voxels=14000,
            cache_scans=not motion,
            threads=1,
            save_every_s=120,
            init=(args.init or None) if motion else None,
            window_augment={} if motion else None,
        )
    )


if __name__ == "__main__":
    main()
