"""What a process pays for its kernels before its first result: numba's JIT against the
extension compiled ahead of time (``staticmap compile-kernels``).

Each row is a fresh process (``python -c``), as the build's and the labeler's are: it imports
the kernels' modules and calls them once on small inputs (the free-space pass's BlockSet and
ray kernel; the network's grid sample, neighbour table, serialization codes, packing and
selective scan through one forward of the shipped weights on a small window), then calls them
again. CPU seconds (``time.process_time``) of the import, the first calls and the second.
``STATICMAP_KERNELS=jit`` gives the JIT rows (numba's ``__pycache__`` warm: a user's second
build). Run from the repository root:

    python benchmarks/bench_kernels.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from _common import machine

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, sys, time
import numpy as np
clock = time.process_time
start = clock()
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.rays import TRACKED, mark_free_space
imported = clock()

def free_space():
    rng = np.random.default_rng(0)
    keys = np.unique(rng.integers(0, 1 << 40, 20000))
    blocks = BlockSet(keys)
    state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
    mark_free_space(np.zeros(3), rng.normal(0, 20, (5000, 3)), IntegratorConfig(), blocks, state)

def network():
    from mambamos.inference.predict import predict_window
    predict_window(MODEL, SCANS, poses=POSES)

rows = {"import": imported - start}
if "network" in sys.argv:
    import torch
    torch.set_num_threads(1)
    from mambamos.checkpoint import load_model
    MODEL = load_model("default")
    rng = np.random.default_rng(1)
    from staticmap.scan import Scan
    SCANS = [Scan(points=(rng.random((4000, 3)) * 40 - 20).astype(np.float32)) for _ in range(8)]
    POSES = [np.eye(4)] * 8
    job = network
else:
    job = free_space
before = clock()
job()
first = clock()
job()
rows.update(first=first - before, second=clock() - first, numba="numba" in sys.modules)
print(json.dumps(rows))
"""


def run(mode: str, part: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("STATICMAP_KERNELS", None)
    if mode == "jit":
        env["STATICMAP_KERNELS"] = "jit"
    done = subprocess.run(
        [sys.executable, "-c", CHILD, part],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"# {machine()}")
    print(f"# python benchmarks/bench_kernels.py --repeat {args.repeat}")
    print("| kernels | mode | numba imported | import s | first calls s | second calls s |")
    print("|---|---|---|---|---|---|")
    for part in ("free-space", "network"):
        for _round in range(args.repeat):  # alternate, so a load that changes touches both
            for mode in ("jit", "aot"):
                rows.setdefault((part, mode), []).append(run(mode, part))
        for mode in ("jit", "aot"):
            runs = rows[(part, mode)]
            cells = [
                f"{statistics.median(r[k] for r in runs):.3f}"
                for k in ("import", "first", "second")
            ]
            print(f"| {part} | {mode} | {runs[0]['numba']} | " + " | ".join(cells) + " |")


rows: dict = {}

if __name__ == "__main__":
    main()
