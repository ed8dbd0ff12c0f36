"""Are a tree's build outputs byte-identical to a recorded run? (refactors must not change results)

Builds the four simulated benchmark sequences of compare_removal.py and the shared KITTI-360
frames with ``staticmap build`` (default settings: MambaMOS, own poses), and hashes what a user
keeps: the per-scan labels, the maps (PLY bodies and headers without the run-id comments) and the
poses. ``record`` writes the hashes to a JSON file, ``check`` compares a tree's against it.

    python benchmarks/check_identical.py record identical.json
    python benchmarks/check_identical.py check identical.json   # exit 1 on any difference
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import machine
from _sequences import drive, ensure_sequence
from compare_removal import SEQUENCES

SIMULATED = ["seed31", "seed32", "seed33", "seed34"]
KITTI360 = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kitti360_drive"
KEPT = ("raw_map.ply", "static_map.ply", "poses.txt", "poses_tum.txt")


def file_hash(path: Path) -> str:
    """sha256 of a file; a PLY's ``comment`` lines (run id, origin time) are left out."""
    data = path.read_bytes()
    if path.suffix == ".ply":
        end = data.index(b"end_header\n") + len(b"end_header\n")
        header = b"".join(
            line for line in data[:end].splitlines(keepends=True) if not line.startswith(b"comment")
        )
        data = header + data[end:]
    return hashlib.sha256(data).hexdigest()


def output_hashes(out: Path) -> dict[str, str]:
    """Hashes of a build folder's maps, poses and labels (one combined hash for the labels)."""
    hashes = {name: file_hash(out / name) for name in KEPT if (out / name).exists()}
    labels = hashlib.sha256()
    for path in sorted((out / "labels").glob("*.label")):
        labels.update(path.name.encode() + path.read_bytes())
    hashes["labels"] = labels.hexdigest()
    return hashes


def build(sequence: Path, out: Path) -> None:
    """``staticmap build SEQUENCE --out OUT`` in a fresh process, as a user runs it."""
    command = [
        sys.executable,
        "-c",
        "from staticmap.cli import main; main()",
        "build",
        str(sequence),
        "--out",
        str(out),
        "--overwrite",
    ]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode:
        raise SystemExit(f"build of {sequence} failed:\n{result.stderr[-2000:]}")


def all_hashes(work: Path, frames: int, kitti360: Path) -> dict[str, dict[str, str]]:
    sequences = {}
    for name in SIMULATED:
        settings = SEQUENCES[name][1]
        sequences[name] = ensure_sequence(work / name, drive(frames, columns=1024, **settings))
    if kitti360.exists():
        sequences["kitti360"] = kitti360
    else:
        print(f"skipping KITTI-360: {kitti360} is absent", file=sys.stderr)
    hashes = {}
    for name, folder in sequences.items():
        out = work / f"build_{name}"
        build(folder, out)
        hashes[name] = output_hashes(out)
        print(f"  {name}: built", file=sys.stderr, flush=True)
    return hashes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["record", "check"])
    parser.add_argument("hashes", type=Path, help="the JSON file of recorded hashes")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument(
        "--kitti360",
        type=Path,
        default=KITTI360,
        help="the shared KITTI-360 frames (skipped when absent)",
    )
    parser.add_argument(
        "--work",
        type=Path,
        default=None,
        help="folder for the sequences and builds (default: a temporary one)",
    )
    args = parser.parse_args()
    print(f"# {machine()}\n# python benchmarks/check_identical.py {args.mode} {args.hashes}")
    with tempfile.TemporaryDirectory() as scratch:
        hashes = all_hashes(args.work or Path(scratch), args.frames, args.kitti360)
    if args.mode == "record":
        args.hashes.write_text(json.dumps({"frames": args.frames, "hashes": hashes}, indent=2))
        print(f"recorded {len(hashes)} builds in {args.hashes}")
        return
    recorded = json.loads(args.hashes.read_text())
    if recorded["frames"] != args.frames:
        raise SystemExit(f"{args.hashes} was recorded with --frames {recorded['frames']}")
    print(f"{'build':<10} {'output':<16} same")
    differences = 0
    for name, files in recorded["hashes"].items():
        for output, digest in files.items():
            same = hashes.get(name, {}).get(output) == digest
            differences += not same
            print(f"{name:<10} {output:<16} {'yes' if same else 'NO'}")
    raise SystemExit(1 if differences else 0)


if __name__ == "__main__":
    main()
