"""The DDP training on Ray workers: Ray Train's ``TorchTrainer`` runs :func:`run_training` on N
workers (gloo on CPUs, NCCL on GPUs), which join the process group Ray sets up as they join the
one ``torchrun`` describes (``WORLD_SIZE``, ``RANK``, ``LOCAL_RANK``). Rank 0 writes
``last.pt`` and ``log.jsonl`` into the run folder as it does under torchrun, so a run resumes as
today, under Ray or not; the run folder must be on a file system every node sees (the node of
rank 0 writes it). Ray Train's own records go to ``OUT/ray/``."""

from __future__ import annotations

import logging
from dataclasses import asdict
from pathlib import Path

from mambamos.errors import MambaMOSError
from mambamos.training.train import TrainSettings

log = logging.getLogger(__name__)


def train_on_ray(
    settings: TrainSettings, address: str | None, workers: int, gpu: bool | None = None
) -> Path:
    """Train with ``workers`` Ray workers on the cluster at ``address`` (``"auto"``, ``IP:PORT``;
    None or ``"local"``: a Ray instance on this machine); the last checkpoint's path. ``gpu``:
    one GPU a worker (None: when the cluster has a GPU for every worker)."""
    try:
        import ray
        from ray.train import RunConfig, ScalingConfig
        from ray.train.torch import TorchConfig, TorchTrainer
    except ImportError as error:
        raise MambaMOSError(
            f"--ray needs Ray Train ({error.name} is missing): pip install 'staticmap[ray]'"
        ) from None

    started = not ray.is_initialized()
    if started:
        ray.init(address=address or "local", log_to_driver=True, configure_logging=False)
    try:
        if gpu is None:
            gpu = ray.cluster_resources().get("GPU", 0) >= workers
        out = Path(settings.out).resolve()
        out.mkdir(parents=True, exist_ok=True)
        settings = TrainSettings(**{**asdict(settings), "out": str(out)})
        log.info("training on %d Ray workers (%s)", workers, "nccl" if gpu else "gloo")
        trainer = TorchTrainer(
            _worker,
            train_loop_config={"settings": asdict(settings)},
            torch_config=TorchConfig(backend="nccl" if gpu else "gloo"),
            scaling_config=ScalingConfig(num_workers=workers, use_gpu=gpu),
            run_config=RunConfig(name="train", storage_path=str(out / "ray")),
        )
        trainer.fit()
    finally:
        if started:
            ray.shutdown()
    return out / "last.pt"


def _worker(config: dict) -> None:
    """One Ray Train worker: the training loop of ``torchrun``'s ranks."""
    from mambamos.training.train import run_training

    run_training(TrainSettings(**config["settings"]))
