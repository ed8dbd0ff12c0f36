"""Training throughput (samples/s) and evaluation speed (frames/s) of MambaMOS on this machine.

Training: optimizer steps (CE + Lovasz, AdamW, batch 1) on simulated 8-scan windows, the
``cpu`` preset with the default-weights crop (at most 14000 voxels) and with the official 80%
sphere crop; evaluation: the official per-frame protocol (window of 8, current scan scored),
the ``cpu`` preset. On CUDA the ``paper`` preset (0.09 m voxels, AMP) is measured as well.
Run from the repository root (simulates its own data under --data unless it exists):

    python benchmarks/bench_training.py [--threads 1] [--steps 6] [--frames 6] [--data /tmp/bench_sim]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path


def simulated(root: Path, beams: int, frames: int) -> Path:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate

    out = root / f"seed7_{beams}beams"
    if not out.exists():
        write_semantic_kitti(
            out,
            simulate(SimulationConfig(frames=frames, seed=7, sensor={"beams": beams})),
            progress=False,
        )
    return out


def train_rate(
    path: Path, preset_name: str, steps: int, max_voxels: int | None, device: str
) -> tuple[float, int]:
    import torch

    from mambamos.model import MambaMOS
    from mambamos.presets import preset
    from mambamos.training.dataset import MultiScanDataset, collate_samples
    from mambamos.training.losses import mos_loss
    from mambamos.training.train import TrainSettings, make_optimizer

    config = preset(preset_name)
    data = MultiScanDataset(
        [path], num_scans=config.num_scans, grid_size=config.grid_size, max_voxels=max_voxels
    )
    model = MambaMOS(config).to(device).train()
    optimizer, scheduler = make_optimizer(
        model, 1e-3, TrainSettings(data=[], out=""), total_steps=steps + 1
    )
    amp = device == "cuda"
    scaler = torch.amp.GradScaler("cuda", enabled=amp)
    times, voxels = [], 0
    for step in range(steps + 1):  # the first step warms up and is not timed
        started = time.perf_counter()
        point, target = collate_samples([data[10 + step]])
        point, target = point.to(torch.device(device)), target.to(device)
        with torch.autocast(device_type=device, dtype=torch.float16, enabled=amp):
            logits = model(point)
        loss = mos_loss(logits.float(), target)["loss"]
        optimizer.zero_grad()
        scaler.scale(loss).backward()
        scaler.step(optimizer)
        scaler.update()
        scheduler.step()
        if device == "cuda":
            torch.cuda.synchronize()
        if step:
            times.append(time.perf_counter() - started)
            voxels += len(point)
    return len(times) / sum(times), voxels // len(times)


def eval_rate(path: Path, preset_name: str, frames: int, device: str) -> float:
    import torch

    from mambamos.data import read_window
    from mambamos.inference.predict import predict_window
    from mambamos.model import MambaMOS
    from mambamos.presets import preset
    from staticmap.datasets import open_sequence

    config = preset(preset_name)
    model = MambaMOS(config).to(device).eval()
    sequence = open_sequence(path)
    predict_window(model, read_window(sequence, 9, config.num_scans))  # warm-up
    started = time.perf_counter()
    for frame in range(10, 10 + frames):
        predict_window(model, read_window(sequence, frame, config.num_scans))
    if device == "cuda":
        torch.cuda.synchronize()
    return frames / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--data", type=Path, default=Path("/tmp/bench_sim"))
    args = parser.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    frames = 12 + max(args.steps, args.frames)
    rows = []
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for beams in (64, 32):
        path = simulated(args.data, beams, frames)
        for device in devices:
            presets = ["cpu"] + (["paper"] if device == "cuda" else [])
            for name in presets:
                crops = [14000, None] if name == "cpu" else [None]
                for crop in crops:
                    rate, voxels = train_rate(path, name, args.steps, crop, device)
                    crop_text = f"<= {crop} voxels" if crop else "80% sphere crop"
                    rows.append(
                        (
                            f"{beams}",
                            device,
                            name,
                            f"train ({crop_text})",
                            f"{rate:.3f} samples/s",
                            voxels,
                        )
                    )
                rows.append(
                    (
                        f"{beams}",
                        device,
                        name,
                        "eval (8-scan window, current scan)",
                        f"{eval_rate(path, name, args.frames, device):.3f} frames/s",
                        "-",
                    )
                )
    cpu = platform.processor() or platform.machine()
    print(
        f"machine: {cpu}, {torch.get_num_threads()} torch threads, torch {torch.__version__}, "
        f"cuda: {torch.cuda.get_device_name() if torch.cuda.is_available() else 'none'}"
    )
    print(
        f"command: python benchmarks/bench_training.py --threads {args.threads} --steps {args.steps} "
        f"--frames {args.frames}"
    )
    print("| beams | device | preset | what | speed | mean voxels |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(str(v) for v in row) + " |")


if __name__ == "__main__":
    main()
