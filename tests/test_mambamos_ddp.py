"""Two CPU processes under torchrun (gloo): DistributedDataParallel keeps the replicas equal.

Run as a script by torchrun inside the test; ``main`` trains a tiny model for a few steps and
rank 0 writes every rank's parameter checksum and sample shard to a JSON file.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mambamos.training.distributed import Distributed, epoch_indices

ROOT = Path(__file__).resolve().parents[1]


def test_epoch_shards_are_disjoint_and_cover_the_epoch():
    shards = [epoch_indices(11, 3, 7, Distributed(rank=r, world=2)) for r in range(2)]
    assert len(shards[0]) == len(shards[1]) == 6
    assert set(shards[0]) | set(shards[1]) == set(range(11))
    assert epoch_indices(11, 3, 7, Distributed()) != epoch_indices(11, 4, 7, Distributed())


@pytest.mark.slow  # two torchrun processes training (about 11 s of the default run)
def test_two_gloo_processes_train_identical_replicas(tmp_path):
    from mambamos_tiny import write_tiny_sequence

    sequence = write_tiny_sequence(tmp_path / "seq", frames=4)
    report = tmp_path / "report.json"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")]),
        "OMP_NUM_THREADS": "1",
    }
    command = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        str(Path(__file__).resolve()),
        str(sequence),
        str(tmp_path / "run"),
        str(report),
    ]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(report.read_text())
    assert result["world"] == 2
    assert result["checksums"][0] == result["checksums"][1]  # gradients were averaged
    assert result["step"] == 2
    log = (tmp_path / "run" / "log.jsonl").read_text().splitlines()
    assert len(log) == 2  # only rank 0 logs


def main(sequence: str, out: str, report: str) -> None:
    import torch
    from mambamos_tiny import TINY_MODEL

    from mambamos.training.train import TrainSettings, run_training

    torch.set_num_threads(1)
    settings = TrainSettings(
        data=[sequence], out=out, model_overrides=TINY_MODEL, epochs=1, max_steps=2, lr=1e-3
    )
    last, model = run_training(settings)
    checksum = torch.tensor(
        [float(sum(p.detach().double().sum() for p in model.parameters()))], dtype=torch.float64
    )
    gathered = [torch.zeros_like(checksum) for _ in range(torch.distributed.get_world_size())]
    torch.distributed.all_gather(gathered, checksum)
    if torch.distributed.get_rank() == 0:
        state = torch.load(last, weights_only=True)
        Path(report).write_text(
            json.dumps(
                {
                    "world": torch.distributed.get_world_size(),
                    "step": state["step"],
                    "checksums": [float(np.round(g.item(), 10)) for g in gathered],
                }
            )
        )
    torch.distributed.destroy_process_group()


if __name__ == "__main__":
    main(*sys.argv[1:4])
