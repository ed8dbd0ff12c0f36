"""``mambamos train --ray``: the DDP training on 2 Ray Train workers (gloo) gives the losses of a
``torchrun`` run of 2 processes with the same seed, and resumes from its checkpoint (issue 32).

Run as a script inside the test: ``torchrun SEQ OUT STEPS`` (by torchrun, one per rank) or
``ray SEQ OUT STEPS MORE KEEP`` (one process, which starts a local Ray instance of 2 CPUs, trains
STEPS steps, copies the run to KEEP/ray-STEPS, then resumes it to MORE steps).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
STEPS = 20


def settings(sequence: str, out: str, steps: int):
    from mambamos_tiny import TINY_MODEL

    from mambamos.training.train import TrainSettings

    return TrainSettings(
        data=[sequence],
        out=out,
        model_overrides=TINY_MODEL,
        epochs=20,
        max_steps=steps,
        lr=1e-3,
        threads=1,
        seed=11,
    )


def run_script(*args: str) -> None:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")]),
        "OMP_NUM_THREADS": "1",
    }
    done = subprocess.run(
        [sys.executable, *args], env=env, capture_output=True, text=True, timeout=400
    )
    assert done.returncode == 0, done.stderr[-4000:]


def losses(run: Path) -> list[tuple[int, float]]:
    lines = (run / "log.jsonl").read_text().splitlines()
    return [(record["step"], record["loss"]) for record in map(json.loads, lines)]


@pytest.mark.slow  # torchrun, then Ray Train twice (4 minutes on 2 busy cores)
def test_two_ray_workers_train_as_torchrun_does_and_resume(tmp_path):
    pytest.importorskip("ray.train.torch")
    from mambamos_tiny import write_tiny_sequence

    sequence = str(write_tiny_sequence(tmp_path / "seq", frames=6))
    script = str(Path(__file__).resolve())
    run_script(
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        script,
        "torchrun",
        sequence,
        str(tmp_path / "torchrun"),
        str(STEPS),
    )
    # On Ray: the same 20 steps, kept aside, then the run resumed from its last.pt for 5 more.
    ray_run = tmp_path / "ray"
    run_script(script, "ray", sequence, str(ray_run), str(STEPS), str(STEPS + 5), str(tmp_path))
    expected, got = losses(tmp_path / "torchrun"), losses(tmp_path / "ray-20")
    assert [step for step, _ in got] == list(range(1, STEPS + 1)) == [s for s, _ in expected]
    # The log keeps 5 decimals: the same steps on the same data, up to float summation order.
    np.testing.assert_allclose([v for _, v in got], [v for _, v in expected], atol=2e-5)
    import torch

    ray_state = torch.load(tmp_path / "ray-20" / "last.pt", weights_only=True)
    torchrun_state = torch.load(tmp_path / "torchrun" / "last.pt", weights_only=True)
    assert ray_state["step"] == torchrun_state["step"] == STEPS
    for name, value in torchrun_state["state_dict"].items():
        torch.testing.assert_close(ray_state["state_dict"][name], value, atol=1e-5, rtol=1e-4)
    # Resumed: the log goes on at step 21 and the checkpoint is at step 25.
    assert [step for step, _ in losses(ray_run)] == list(range(1, STEPS + 6))
    assert torch.load(ray_run / "last.pt", weights_only=True)["step"] == STEPS + 5


def main(mode: str, sequence: str, out: str, *steps: str) -> None:
    import torch

    torch.set_num_threads(1)
    if mode == "torchrun":
        from mambamos.training.train import run_training

        run_training(settings(sequence, out, int(steps[0])))
        torch.distributed.destroy_process_group()
        return
    import shutil

    import ray

    from mambamos.training.on_ray import train_on_ray

    first, then, keep = steps
    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False)
    train_on_ray(settings(sequence, out, int(first)), None, workers=2)
    shutil.copytree(out, Path(keep) / f"ray-{first}")  # the run as it was, for the comparison
    train_on_ray(settings(sequence, out, int(then)), None, workers=2)  # resumes from last.pt
    ray.shutdown()


if __name__ == "__main__":
    main(*sys.argv[1:])
