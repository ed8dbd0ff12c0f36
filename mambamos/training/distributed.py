"""Processes and devices: the ``torchrun`` process group and sharding an epoch."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class Distributed:
    rank: int = 0
    world: int = 1
    device: torch.device = torch.device("cpu")

    @property
    def main(self) -> bool:
        return self.rank == 0


def setup_distributed() -> Distributed:
    """Join the process group that ``torchrun`` describes in the environment, if any."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    if world <= 1:
        return Distributed(device=torch.device("cuda" if cuda else "cpu"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if not torch.distributed.is_initialized():
        torch.distributed.init_process_group(backend="nccl" if cuda else "gloo")
    if cuda:
        torch.cuda.set_device(local)
    return Distributed(
        rank=torch.distributed.get_rank(),
        world=torch.distributed.get_world_size(),
        device=torch.device(f"cuda:{local}" if cuda else "cpu"),
    )


def epoch_indices(n: int, epoch: int, seed: int, dist: Distributed) -> list[int]:
    """This rank's share of the epoch's permutation (equal shares: the tail is wrapped)."""
    order = np.random.default_rng([seed, epoch]).permutation(n)
    per_rank = -(-n // dist.world)
    order = np.concatenate([order, order[: per_rank * dist.world - n]])
    return order[dist.rank :: dist.world].tolist()
