"""What the map keeps of the road and of the ego car on the shared nuScenes scenes (issue 28).

Builds each scene with ``staticmap build`` from a source tree (``--tree``: this checkout, or
main for the "before" rows) and scores the written ``labels/`` (9 kept, 251 removed, 0 cropped
or dropped) against the per-point nuScenes classes in ``lidarseg/``:

- ground removed: road, other flat, sidewalk and terrain (24-27) points not kept, in % of them;
- permanent SA: permanent classes (24-30, 9, 12, 13) kept, in %;
- moving DA: moving classes (32-39) not kept, in % (the report's own DA beside it);
- ego kept: ego-vehicle returns (31) kept in the static map.

Usage: ``python benchmarks/nuscenes_ground.py --tree <checkout> --out /tmp/before``; the table
goes to stdout (machine line first), each row also to ``OUT/rows.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine, tree_environment

log = logging.getLogger("nuscenes_ground")

GROUND = (24, 25, 26, 27)
PERMANENT = (24, 25, 26, 27, 28, 29, 30, 9, 12, 13)
MOVING = tuple(range(32, 40))
EGO = 31
KEPT = 9
SCENES = ("nuscenes_0001", "nuscenes_0002", "nuscenes_0004")
MODES = {"free space only": ["--labeler", "none"], "default": []}
POSES = {"ground-truth": ["--poses", "ground-truth"], "estimated": []}


def score(scene: Path, build: Path) -> dict:
    """Point counts of the build's labels/ against the scene's lidarseg/ classes."""
    counts = {"ground": [0, 0], "permanent": [0, 0], "moving": [0, 0], "ego": [0, 0]}
    for label_file in sorted((build / "labels").glob("*.label")):
        kept = np.fromfile(label_file, np.uint32) == KEPT
        classes = np.fromfile(scene / "lidarseg" / f"{label_file.stem}.lidarseg", np.uint8)
        if len(classes) != len(kept):
            raise ValueError(f"{label_file}: {len(kept)} labels for {len(classes)} classes")
        for name, ids in (
            ("ground", GROUND),
            ("permanent", PERMANENT),
            ("moving", MOVING),
            ("ego", (EGO,)),
        ):
            member = np.isin(classes, ids)
            counts[name][0] += int(member.sum())
            counts[name][1] += int((member & kept).sum())
    report = json.loads((build / "report.json").read_text())
    ground, permanent, moving, ego = (counts[k] for k in ("ground", "permanent", "moving", "ego"))
    return {
        "ground_removed_%": round(100.0 * (1 - ground[1] / max(ground[0], 1)), 3),
        "permanent_SA": round(100.0 * permanent[1] / max(permanent[0], 1), 2),
        "moving_DA": round(100.0 * (1 - moving[1] / max(moving[0], 1)), 1),
        "report_DA": report.get("DA"),
        "ego_kept": ego[1],
        "ego_returns": ego[0],
        "ego_cropped": report.get("ego_returns_cropped"),
        "seconds": round(sum(report.get("seconds", {}).values()), 1),
    }


def build(tree: Path, scene: Path, out: Path, extra: list[str]) -> None:
    command = [
        sys.executable,
        "-c",
        "from staticmap.cli import main; main()",
        "build",
        str(scene),
        "--out",
        str(out),
        "--overwrite",
        *extra,
    ]
    log.info("%s", " ".join(command))
    # In the tree's folder: ``python -c`` puts the working folder first on the path.
    done = subprocess.run(
        command, env=tree_environment(tree, 0), capture_output=True, text=True, cwd=tree
    )
    if done.returncode:
        raise RuntimeError(f"build failed ({done.returncode}): {done.stderr[-2000:]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument(
        "--data", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    parser.add_argument("--poses", nargs="+", default=list(POSES), choices=list(POSES))
    parser.add_argument("--extra", default="", help="more build options, space-separated")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args.out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(
        ["git", "-C", str(args.tree), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    header = (
        f"machine: {machine()}\ntree: {args.tree} ({commit})\ncommand: "
        f"{' '.join(sys.argv)}\n\n| scene | poses | build | ground removed % | permanent "
        "SA | moving DA (report DA) | ego kept / returns (cropped) | s |\n"
        "|---|---|---|---|---|---|---|---|"
    )
    print(header, flush=True)
    for scene in args.scenes:
        for poses in args.poses:
            for mode in args.modes:
                out = args.out / f"{scene}_{poses}_{mode.replace(' ', '_')}"
                start = time.perf_counter()
                build(
                    args.tree,
                    args.data / scene,
                    out,
                    POSES[poses] + MODES[mode] + args.extra.split(),
                )
                row = {
                    "scene": scene,
                    "poses": poses,
                    "mode": mode,
                    **score(args.data / scene, out),
                    "wall_s": round(time.perf_counter() - start, 1),
                }
                with open(args.out / "rows.jsonl", "a") as handle:
                    handle.write(json.dumps(row) + "\n")
                print(
                    f"| {scene} | {poses} | {mode} | {row['ground_removed_%']:.3f} | "
                    f"{row['permanent_SA']:.2f} | {row['moving_DA']:.1f} ({row['report_DA']}) | "
                    f"{row['ego_kept']:,} / {row['ego_returns']:,} ({row['ego_cropped']}) | "
                    f"{row['wall_s']} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
