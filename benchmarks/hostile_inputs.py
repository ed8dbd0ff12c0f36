"""Issue 25's hostile inputs, measured: exit status, seconds to the error, peak memory, and
whether any input file changed, for every case of tests/hostile_cases.py.

    .venv/bin/python benchmarks/hostile_inputs.py [--keep DIR]

Each case runs the real command line in a fresh process on its own copy of a 4-scan simulated
sequence; the peak is the child's VmHWM. The tests assert the behaviour; this script gives the
numbers the issue asks for (within 2 s, at most 200 MB).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _common import machine  # noqa: E402
from hostile_cases import CASES, Workspace, run_probe  # noqa: E402


def make_sequence(root: Path) -> Path:
    from staticmap.datasets import write_semantic_kitti
    from staticmap.simulation import SimulationConfig, simulate
    from staticmap.simulation.config import SensorConfig

    config = SimulationConfig(frames=4, seed=6, sensor=SensorConfig(beams=16, columns=256))
    return write_semantic_kitti(
        root / "original" / "seq",
        simulate(config),
        progress=False,
        extra_text={"simulation.yaml": "frames: 4\nseed: 6\n"},
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--keep", type=Path, help="Workspace folder to keep (default: a temporary one)."
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or Path(scratch)
        root.mkdir(parents=True, exist_ok=True)
        space = Workspace(root, make_sequence(root))
        print(f"# hostile inputs ({time.strftime('%Y-%m-%d %H:%M')}), {machine()}")
        print(f"# command: {' '.join([Path(sys.executable).name, *sys.argv])}")
        print("| case | rc | s | peak MB | inputs changed | error |")
        print("|---|---|---|---|---|---|")
        worst_seconds = worst_mb = 0.0
        for name, make in CASES.items():
            probe = make(space)
            outcome = run_probe(probe)
            lines = outcome.stderr.strip().splitlines()
            message = lines[-1] if lines else ""
            message = message.replace(str(root), "...")
            ok = outcome.returncode == 2 and len(lines) == 1 and probe.expect in message
            worst_seconds = max(worst_seconds, outcome.seconds)
            worst_mb = max(worst_mb, outcome.peak_mb)
            print(
                f"| {name} | {outcome.returncode}{'' if ok else ' (!)'} | {outcome.seconds:.2f} "
                f"| {outcome.peak_mb:.0f} | {len(outcome.changed)} | `{message[:110]}` |"
            )
        print(f"\nslowest {worst_seconds:.2f} s, largest peak {worst_mb:.0f} MB")


if __name__ == "__main__":
    main()
