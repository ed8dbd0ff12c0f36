"""build-many across a two-node Ray cluster on one machine (issue 32): 4 drives, a node each.

Starts a head (``ray start --head``, 1 CPU, resource ``head``) and a second node (``ray start
--address``, 1 CPU, resource ``second``), both on the loopback address, runs
``staticmap build-many ... --ray 127.0.0.1:PORT --cpus-per-drive 1`` and prints which node
built each drive (from summary.json), then ``ray stop`` (which stops every Ray process of this
machine: run it where no other Ray runs).

    python benchmarks/two_nodes.py [--drives 4] [--frames 6] [--port 6391]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

ROOT = Path(__file__).resolve().parents[1]
RAY = [sys.executable, "-m", "ray.scripts.scripts"]
CLI = [sys.executable, "-c", "from staticmap.cli import main; main()"]


def make_drives(root: Path, drives: int, frames: int) -> list[Path]:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate
    from staticmap.simulation.config import SensorConfig

    config = SimulationConfig(
        frames=drives * frames, seed=5, standstill=0.0, sensor=SensorConfig(beams=16, columns=256)
    )
    scans = list(simulate(config))
    made = []
    for part in range(drives):
        path = root / f"drive{part + 1}"
        write_semantic_kitti(path, scans[part * frames : (part + 1) * frames], progress=False)
        made.append(path)
    return made


def start_nodes(port: int, env: dict) -> None:
    """The head and a second node, each with 1 CPU and a resource named after it."""
    common = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats"]
    head = [*RAY, "start", "--head", "--port", str(port), "--include-dashboard", "false"]
    subprocess.run([*head, *common, "--resources", '{"head": 1}'], env=env, check=True)
    second = [*RAY, "start", "--address", f"127.0.0.1:{port}", "--resources", '{"second": 1}']
    # Ports of its own: the head's agents hold the defaults.
    second += ["--dashboard-agent-listen-port", str(port + 10)]
    second += ["--dashboard-agent-grpc-port", str(port + 11)]
    second += ["--metrics-export-port", str(port + 12), "--runtime-env-agent-port", str(port + 13)]
    second += ["--min-worker-port", str(port + 100), "--max-worker-port", str(port + 199)]
    subprocess.run([*second, *common], env=env, check=True)


def node_names(address: str) -> dict[str, str]:
    """node id -> 'head' / 'second' (the custom resource each node was started with)."""
    import ray

    ray.init(address=address, log_to_driver=False, configure_logging=False)
    try:
        names = {}
        for node in ray.nodes():
            resources = node["Resources"]
            names[node["NodeID"]] = "head" if "head" in resources else "second"
        return names
    finally:
        ray.shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drives", type=int, default=4)
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--port", type=int, default=6391)
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # the nodes' workers import this tree
    address = f"127.0.0.1:{args.port}"
    print(machine())
    print(" ".join(["python", "benchmarks/two_nodes.py", *sys.argv[1:]]))
    with tempfile.TemporaryDirectory(prefix="two_nodes-") as folder:
        drives = make_drives(Path(folder) / "drives", args.drives, args.frames)
        out = Path(folder) / "many"
        try:
            start_nodes(args.port, env)
            time.sleep(2)  # the second node registers
            names = node_names(address)
            command = [*CLI, "build-many", *map(str, drives), "--out", str(out)]
            command += ["--ray", address, "--cpus-per-drive", "1"]
            command += ["--labeler", "oracle", "--poses", "ground-truth"]
            print(
                "$ staticmap build-many drive1..4 --out many --ray",
                address,
                "--cpus-per-drive 1 --labeler oracle --poses ground-truth",
            )
            start = time.perf_counter()
            done = subprocess.run(command, env=env, capture_output=True, text=True)
            wall = time.perf_counter() - start
            print(done.stdout[-4000:])
            if done.returncode != 0:
                raise SystemExit(done.stderr[-3000:])
        finally:
            subprocess.run([*RAY, "stop"], env=env, capture_output=True)
        summary = json.loads((out / "summary.json").read_text())
        print(f"{summary['nodes']} nodes, {summary['cpus']} CPUs; wall {wall:.1f} s")
        print("| drive | node | node id | node ip | pid | scans | time [s] |")
        print("| --- | --- | --- | --- | ---: | ---: | ---: |")
        for row in summary["rows"]:
            name = names.get(row.get("node_id"), "?")
            print(
                f"| {row['drive']} | {name} | {row.get('node_id', '')[:12]} | "
                f"{row.get('node_ip')} | {row.get('pid')} | {row.get('scans')} | "
                f"{row.get('seconds')} |"
            )
        used = {names.get(row.get("node_id")) for row in summary["rows"]}
        print(f"nodes used: {sorted(used)}")
        if used != {"head", "second"}:
            raise SystemExit("the drives did not run on both nodes")


if __name__ == "__main__":
    main()
