"""Training MambaMOS: CE + Lovasz, AdamW (block params at 0.1x lr), OneCycle, resumable checkpoints.

One process trains on the CPU or one GPU; launched by ``torchrun`` (``WORLD_SIZE`` > 1) every
process joins a ``torch.distributed`` group (NCCL on CUDA, gloo on CPU), the model is wrapped in
``DistributedDataParallel`` and each rank takes every ``world``-th sample of the epoch's
permutation. Rank 0 writes ``last.pt`` (model, optimizer, scheduler, scaler, step, settings)
every ``save_every_s`` seconds and at the end, and one JSON line per step to ``log.jsonl``.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mambamos.checkpoint import save_checkpoint
from mambamos.model import MambaMOS
from mambamos.presets import ModelConfig, preset
from mambamos.training.dataset import MultiScanDataset, collate_samples
from mambamos.training.distributed import epoch_indices, setup_distributed
from mambamos.training.losses import mos_loss
from mambamos.training.window_augment import WindowAugmentConfig

log = logging.getLogger(__name__)


@dataclass
class TrainSettings:
    data: list[str]
    out: str  # the run folder (last.pt, log.jsonl, settings.json); no default into the working folder
    preset: str = "cpu"
    model_overrides: dict = field(default_factory=dict)
    epochs: float = (
        50  # may be fractional: the schedule spans ceil(epochs x batches per epoch) steps
    )
    batch_size: int = 1  # per process
    lr: float | None = None  # base lr; None: 8e-5 x global batch (official) for paper, 2e-3 for cpu
    block_lr_scale: float = 0.1
    # The window context (mambamos.blocks.window_context) starts at zero when fine-tuning weights made
    # without it; AdamW moves a weight by about lr per step, so at a fine-tuning lr (5e-4) it would
    # take thousands of steps to shift whole windows' features. 10x lets ~1,000 steps do it.
    context_lr_scale: float = 10.0
    weight_decay: float = 0.005
    crop_rate: float = 0.8
    max_voxels: int | None = None
    max_steps: int | None = None  # stop early (the schedule still spans all epochs)
    save_every_s: float = 300.0
    amp: bool = True  # only on CUDA
    cache_scans: bool = False  # keep every scan read in memory (small data sets, slow disks)
    threads: int | None = None
    seed: int = 1024
    resume: bool = True
    init: str | None = None  # start from these weights (file or shipped name); fresh optimizer
    # Normalize with the running BatchNorm statistics while training (and leave them as they are),
    # as inference does. With one window per step, training-mode BatchNorm normalizes each window
    # by its own statistics, which hides window-level facts such as "no older scan": default.pt
    # flagged 0.7-8 % of a lone scan with per-window statistics and 25-38 % with the running ones
    # (issue 10). The affine BatchNorm parameters still train.
    freeze_batch_norm: bool = False
    # Train only the parameters whose names contain this string (None: all), e.g.
    # "head_window_context": the lone-scan prior alone, with every feature of the init weights kept
    # (the BatchNorm running statistics are frozen as well).
    train_only: str | None = None
    # The complement: parameters whose names contain this string keep the init weights' values,
    # e.g. "head_window_context" to train the body while the lone-scan prior stays as it was.
    keep_fixed: str | None = None
    # Window transforms that remove appearance shortcuts (mambamos.training.window_augment): None (the
    # official augmentations only), or WindowAugmentConfig fields ({} for its defaults).
    window_augment: dict | None = None
    # The sensor-frame crop of ``mambamos predict`` on every training scan (``"auto"``, ``"box"``,
    # ``"off"``: mambamos.frontend.sensor_cropped); None: every return, the ego vehicle's too
    # (nuScenes: 9,000 a scan, labelled 0 and so never supervised, but in every window's input).
    ego_crop: str | None = None


def base_lr(settings: TrainSettings, world: int) -> float:
    if settings.lr is not None:
        return settings.lr
    return 8e-5 * settings.batch_size * world if settings.preset == "paper" else 2e-3


def make_optimizer(model: torch.nn.Module, lr: float, settings: TrainSettings, total_steps: int):
    """AdamW with groups (names containing ``block`` at ``block_lr_scale``, the window context, when
    the model has one, at ``context_lr_scale``) and OneCycle."""
    named = list(model.named_parameters())
    block = [p for n, p in named if "block" in n]
    context = [p for n, p in named if "window_context" in n]
    other = [p for n, p in named if "block" not in n and "window_context" not in n]
    groups = [(other, lr), (block, lr * settings.block_lr_scale)]
    if context:
        groups.append((context, lr * settings.context_lr_scale))
    optimizer = torch.optim.AdamW(
        [{"params": params, "lr": group_lr} for params, group_lr in groups],
        lr=lr,
        weight_decay=settings.weight_decay,
    )
    scheduler = torch.optim.lr_scheduler.OneCycleLR(
        optimizer,
        max_lr=[group_lr for _, group_lr in groups],
        total_steps=max(total_steps, 1),
        pct_start=0.05,
        anneal_strategy="cos",
        div_factor=10.0,
        final_div_factor=1000.0,
    )
    return optimizer, scheduler


def parameters_named(model: torch.nn.Module, part: str, setting: str) -> list[str]:
    """Names of the parameters that contain ``part``; a clear error (naming ``setting``) if none."""
    names = [name for name, _ in model.named_parameters() if part in name]
    if not names:
        raise ValueError(f"{setting}={part!r} names no parameter of the model")
    return names


def freeze_batch_norm(model: torch.nn.Module) -> int:
    """Put every BatchNorm layer in eval mode (running statistics used, not updated); the count."""
    layers = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    for layer in layers:
        layer.eval()
    return len(layers)


def train_step(
    net: torch.nn.Module,
    point,
    target: torch.Tensor,
    optimizer,
    scheduler,
    scaler,
    use_amp: bool = False,
) -> dict[str, torch.Tensor]:
    """One optimizer step on a batch (CE + Lovasz, class 0 ignored); returns the losses."""
    with torch.autocast(device_type=target.device.type, dtype=torch.float16, enabled=use_amp):
        logits = net(point)
    losses = mos_loss(logits.float(), target)
    optimizer.zero_grad(set_to_none=True)
    scaler.scale(losses["loss"]).backward()
    scaler.step(optimizer)
    scaler.update()
    scheduler.step()
    return losses


def save_training_state(
    path: Path, model: MambaMOS, optimizer, scheduler, scaler, step: int, settings: TrainSettings
) -> None:
    # The weights file itself, with what resuming needs beside it: one writer of the format.
    save_checkpoint(
        model,
        path,
        extra={
            "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(),
            "scaler": scaler.state_dict(),
            "step": step,
            "settings": asdict(settings),
        },
    )


def step_seed(seed: int, step: int, rank: int, world: int) -> int:
    """torch's seed for a training step on a rank: one per (seed, step, rank)."""
    return (seed * 1_000_003 + step) * world + rank


def train(settings: TrainSettings) -> Path:
    """Run (or resume) a training; returns the path of the last checkpoint."""
    return run_training(settings)[0]


def run_training(settings: TrainSettings) -> tuple[Path, MambaMOS]:
    """As :func:`train`, also returning the trained model (the local replica under DDP)."""
    if settings.threads:
        torch.set_num_threads(settings.threads)
    dist = setup_distributed()
    torch.manual_seed(settings.seed + dist.rank)
    out = Path(settings.out)
    config: ModelConfig = preset(settings.preset, **settings.model_overrides)
    dataset = _dataset(settings, config)
    per_rank = -(-len(dataset) // dist.world)  # ceil divisions
    batches_per_epoch = -(-per_rank // settings.batch_size)
    total_steps = int(np.ceil(batches_per_epoch * settings.epochs))
    model = _trainable_model(settings, config, dist.device)
    optimizer, scheduler = make_optimizer(
        model, base_lr(settings, dist.world), settings, total_steps
    )
    use_amp = settings.amp and dist.device.type == "cuda"
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp)
    run = _Run(
        settings,
        dist,
        dataset,
        model,
        optimizer,
        scheduler,
        scaler,
        use_amp,
        out,
        batches_per_epoch,
    )
    step = _restored_step(run, config, total_steps)
    if dist.main:
        out.mkdir(parents=True, exist_ok=True)
        (out / "settings.json").write_text(json.dumps(asdict(settings), indent=2))
    stop = total_steps if settings.max_steps is None else min(total_steps, settings.max_steps)
    _train_steps(run, step, stop)
    if dist.world > 1:
        torch.distributed.barrier()
    return run.last, model


def _dataset(settings: TrainSettings, config: ModelConfig) -> MultiScanDataset:
    return MultiScanDataset(
        settings.data,
        num_scans=config.num_scans,
        grid_size=config.grid_size,
        augment=True,
        crop_rate=settings.crop_rate,
        max_voxels=settings.max_voxels,
        seed=settings.seed,
        cache_scans=settings.cache_scans,
        window_augment=None
        if settings.window_augment is None
        else WindowAugmentConfig(**settings.window_augment),
        ego=settings.ego_crop,
    )


def _trainable_model(
    settings: TrainSettings, config: ModelConfig, device: torch.device
) -> MambaMOS:
    """A fresh model with only the parameters ``train_only`` names (or all but ``keep_fixed``)
    left to train."""
    model = MambaMOS(config).to(device)
    if settings.train_only is not None:
        trained = parameters_named(model, settings.train_only, "train_only")
        for name, parameter in model.named_parameters():
            parameter.requires_grad_(name in trained)
        log.info("training only %s", ", ".join(trained))
    if settings.keep_fixed is not None:
        fixed = parameters_named(model, settings.keep_fixed, "keep_fixed")
        for name in fixed:
            model.get_parameter(name).requires_grad_(False)
        log.info("keeping fixed %s", ", ".join(fixed))
    return model


@dataclass
class _Run:
    """What the training loop works with."""

    settings: TrainSettings
    dist: object
    dataset: MultiScanDataset
    model: MambaMOS
    optimizer: torch.optim.Optimizer
    scheduler: object
    scaler: object
    use_amp: bool
    out: Path
    batches_per_epoch: int

    @property
    def last(self) -> Path:
        return self.out / "last.pt"

    def save(self, step: int) -> None:
        save_training_state(
            self.last, self.model, self.optimizer, self.scheduler, self.scaler, step, self.settings
        )


def _restored_step(run: _Run, config: ModelConfig, total_steps: int) -> int:
    """The step to start at: the run folder's ``last.pt`` when resuming (weights, optimizer,
    schedule), else 0 (from ``init`` weights when given)."""
    settings, model, last = run.settings, run.model, run.last
    if settings.init and not (settings.resume and last.exists()):
        from mambamos.checkpoint import load_model

        model.load_state_dict(load_model(settings.init, config).state_dict())
        log.info("initialized from %s", settings.init)
    if not (settings.resume and last.exists()):
        return 0
    state = torch.load(last, map_location=run.dist.device, weights_only=True)
    model.load_state_dict(state["state_dict"])
    run.optimizer.load_state_dict(state["optimizer"])
    run.scheduler.load_state_dict(state["scheduler"])
    run.scaler.load_state_dict(state["scaler"])
    step = int(state["step"])
    log.info("resumed %s at step %d of %d", last, step, total_steps)
    return step


def _train_steps(run: _Run, step: int, stop: int) -> None:
    """Steps ``step``..``stop``, epoch by epoch, logged and checkpointed every
    ``save_every_s`` seconds and at the end."""
    settings, dist, model = run.settings, run.dist, run.model
    net = model
    if dist.world > 1:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[dist.device.index] if dist.device.type == "cuda" else None
        )
    net.train()
    if (
        settings.freeze_batch_norm or settings.train_only is not None
    ):  # train_only keeps every statistic too
        freeze_batch_norm(model)
    saved_at = time.monotonic()
    progress = tqdm(total=stop, initial=step, desc="training", unit="step", disable=not dist.main)
    log_file = (run.out / "log.jsonl").open("a") if dist.main else None
    try:
        while step < stop:
            epoch, offset = divmod(step, run.batches_per_epoch)
            run.dataset.set_epoch(epoch)
            indices = epoch_indices(len(run.dataset), epoch, settings.seed, dist)
            batches = [
                indices[i : i + settings.batch_size]
                for i in range(0, len(indices), settings.batch_size)
            ]
            for batch in batches[offset:]:
                if step >= stop:
                    break
                started = time.perf_counter()
                # torch's own draws (the pooling's order shuffles) from a seed of the step, so
                # that a resumed run takes the draws of an uninterrupted one
                torch.manual_seed(step_seed(settings.seed, step, dist.rank, dist.world))
                point, target = collate_samples([run.dataset[i] for i in batch])
                point, target = point.to(dist.device), target.to(dist.device)
                losses = train_step(
                    net, point, target, run.optimizer, run.scheduler, run.scaler, run.use_amp
                )
                step += 1
                seconds = time.perf_counter() - started
                rate = len(batch) * dist.world / seconds
                record = {
                    "step": step,
                    "epoch": epoch,
                    **{k: round(float(v.detach()), 5) for k, v in losses.items()},
                    "lr": run.scheduler.get_last_lr()[0],
                    "samples_per_s": round(rate, 4),
                    "voxels": len(point),
                    "time": round(time.time(), 1),
                }
                progress.update(1)
                progress.set_postfix(loss=f"{record['loss']:.3f}", samples_s=f"{rate:.2f}")
                if log_file is not None:
                    log_file.write(json.dumps(record) + "\n")
                    log_file.flush()
                    if time.monotonic() - saved_at > settings.save_every_s:
                        run.save(step)
                        saved_at = time.monotonic()
        if dist.main:
            run.save(step)
    finally:
        progress.close()
        if log_file is not None:
            log_file.close()
