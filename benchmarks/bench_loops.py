"""Loop detection on six simulated town styles: revisits found, false closures, ATE.

For each town style (block size, number of blocks, street width, building density, speed,
sensor) one drive of a full route plus ``--extra`` metres (back to where it started) is
simulated and run through KISS-ICP once. The registered scans feed two loop detectors with
both candidate sources (map_closures and proximity):

1. with the odometry poses (the drive as it is);
2. with the odometry poses carrying an injected yaw drift of ``--drift`` degrees per metre
   travelled (a revisit after a long drive with drift).

Each detector's closures go through the pose graph, and the proximity source proposes again
from the graph's solution (``staticmap.poses.loop_passes``: a second round). A revisit is a local
map whose true path comes within 10 m of an earlier map's, at least ``proximity.min_travel`` m
of path back, and that, placed by the ground-truth poses, shares at least ``min_overlap`` of its voxels with it
(``staticmap.poses.loops.revisits``); it is found when
a closure the graph used joins it to an earlier map within 1 m / 2 deg of the ground truth;
a used closure off by more is a false closure. "map_closures alone" counts the revisits found
by used closures that map_closures proposed (the same run: without the proximity source's
closures there is also no drift correction for it to use).

Run:  python benchmarks/bench_loops.py [--towns NAME,...] [--drift 0.03] [--extra 40]
Prints markdown tables with the machine and the command. Towns run one after another.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time

import numpy as np
from _common import machine

# name: (what differs, SimulationConfig fields)
TOWNS = {
    "one-block-64": (
        "90x60 m block, 10 m/s, HDL-64E 512 columns, 10 Hz",
        {"speed": 10.0, "sensor": {"model": "hdl-64e", "columns": 512}},
    ),
    "big-block-fast": (
        "140x90 m block, 14 m/s, HDL-32E, 10 Hz",
        {
            "speed": 14.0,
            "sensor": {"model": "hdl-32e", "columns": 512},
            "world": {"block_width": 140.0, "block_height": 90.0, "corner_radius": 20.0},
        },
    ),
    "two-blocks-wide-sparse": (
        (
            "2x1 blocks 60x50 m round the outside, facades +8 m, gaps x3, "
            "hedges, 10 m/s, HDL-32E, 10 Hz"
        ),
        {
            "speed": 10.0,
            "sensor": {"model": "hdl-32e", "columns": 512},
            "world": {
                "block_width": 60.0,
                "block_height": 50.0,
                "corner_radius": 12.0,
                "hedges": 0.3,
            },
            "town": {
                "route": "perimeter",
                "blocks_x": 2,
                "blocks_y": 1,
                "facade_setback": 8.0,
                "building_gap": 3.0,
            },
        },
    ),
    "three-blocks-two-way": (
        ("3x1 blocks 60x45 m, one street driven both ways, 8 m/s, HDL-32E, 5 Hz"),
        {
            "speed": 8.0,
            "rate_hz": 5.0,
            "sensor": {"model": "hdl-32e", "columns": 512},
            "world": {"block_width": 60.0, "block_height": 45.0, "corner_radius": 12.0},
            "town": {"route": "three_blocks"},
        },
    ),
    "grid-2x2-tour": (
        "2x2 blocks 50x40 m, 4 streets driven both ways, 10 m/s, HDL-32E, 5 Hz",
        {
            "speed": 10.0,
            "rate_hz": 5.0,
            "sensor": {"model": "hdl-32e", "columns": 512},
            "world": {"block_width": 50.0, "block_height": 40.0, "corner_radius": 10.0},
            "town": {"route": "grid_tour"},
        },
    ),
    "small-dense-slow": (
        "50x40 m block, gaps x0.3, 4 m/s, HDL-32E, 5 Hz",
        {
            "speed": 4.0,
            "rate_hz": 5.0,
            "sensor": {"model": "hdl-32e", "columns": 512},
            "world": {"block_width": 50.0, "block_height": 40.0, "corner_radius": 10.0},
            "town": {"building_gap": 0.3},
        },
    ),
}


def town_config(fields: dict, extra: float, seed: int):
    """The town's config with frames for one route length plus ``extra`` metres."""
    from staticmap.simulation import SimulationConfig, simulate

    config = SimulationConfig.model_validate({**fields, "seed": seed, "frames": 20000})
    probe = simulate(config)
    target = probe.loop.length + extra
    seconds = float(np.searchsorted(probe.ego.arc, target)) * 0.01  # EgoMotion steps 10 ms
    frames = math.ceil(seconds * config.rate_hz) + 1
    return config.model_copy(update={"frames": frames}), probe.loop.length


def drifted_step(step: np.ndarray, degrees_per_m: float) -> np.ndarray:
    """An odometry step (4,4) with a yaw error growing with its length."""
    from scipy.spatial.transform import Rotation

    yaw = np.eye(4)
    yaw[:3, :3] = Rotation.from_euler(
        "z", degrees_per_m * np.linalg.norm(step[:3, 3]), degrees=True
    ).as_matrix()
    return yaw @ step


def evaluate(detector, poses, truth, graph_config, seconds: float) -> dict:
    from staticmap.poses.loop_passes import close_loops
    from staticmap.poses.loops.revisits import score_revisits, true_revisits
    from staticmap.poses.trajectory import trajectory_error

    config = detector.config
    start = time.perf_counter()
    result = close_loops(poses, detector, graph_config)  # the graph, and more rounds of candidates
    seconds += time.perf_counter() - start
    revisits = true_revisits(
        detector.local_maps,
        truth,
        config.min_overlap,
        config.voxel_size,
        config.proximity.min_travel,
    )
    score = score_revisits(revisits, result.accepted, truth)
    places = score_revisits(
        revisits, [c for c in result.accepted if "map_closures" in c.origins], truth
    )
    used = {s: sum(s in c.origins for c in result.accepted) for s in detector.counts}
    return {
        "maps": len(detector.local_maps),
        "revisits": len(revisits),
        "recall": score.recall,
        "recall_places": places.recall,
        "false": len(score.false_closures),
        "missed": score.missed,
        "counts": detector.counts,
        "used": used,
        "accepted": len(result.accepted),
        "rounds": list(detector.rounds),
        "seconds": seconds,
        "ate_before": trajectory_error(poses, truth).ate_rmse,
        "ate_after": trajectory_error(result.poses, truth).ate_rmse,
    }


def run_town(fields: dict, extra: float, drift: float, seed: int) -> dict:
    from staticmap.poses.loops.detector import LoopDetector
    from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
    from staticmap.simulation import simulate

    config, length = town_config(fields, extra, seed)
    sequence = simulate(config)
    poses_config = resolve_config(PosesConfig(), sequence)
    clean = LoopDetector(poses_config.loops, poses_config.odometry.max_range)
    drifting = LoopDetector(poses_config.loops, poses_config.odometry.max_range)
    seconds = {"clean": 0.0, "drift": 0.0}
    odometry, drift_poses = [], []

    def feed(frame) -> None:
        pose = frame.pose
        if odometry:
            pose = drift_poses[-1] @ drifted_step(np.linalg.inv(odometry[-1]) @ frame.pose, drift)
        odometry.append(frame.pose)
        drift_poses.append(pose)
        for name, detector, fed in (("clean", clean, frame.pose), ("drift", drifting, pose)):
            start = time.perf_counter()
            detector.add(len(odometry) - 1, frame.points, fed)
            seconds[name] += time.perf_counter() - start

    start = time.perf_counter()
    run = run_odometry(sequence, poses_config.odometry, feed, progress=False)
    wall = time.perf_counter() - start
    for name, detector in (("clean", clean), ("drift", drifting)):
        start = time.perf_counter()
        detector.finish()
        seconds[name] += time.perf_counter() - start
    truth = sequence.poses
    graph = poses_config.graph
    return {
        "frames": config.frames,
        "route_m": length,
        "odometry_s": run.seconds,
        "wall_s": wall,
        "clean": evaluate(clean, run.poses, truth, graph, seconds["clean"]),
        "drift": evaluate(drifting, np.stack(drift_poses), truth, graph, seconds["drift"]),
    }


def _row(name: str, town: dict, case: str) -> str:
    r = town[case]
    c, u = r["counts"], r["used"]
    return (
        f"| {name} | {town['frames']} / {town['route_m']:.0f} m | {r['maps']} | {r['revisits']} "
        f"| {c['map_closures']['candidates']} / {c['proximity']['candidates']} "
        f"| {c['map_closures']['verified']} / {c['proximity']['verified']} "
        f"| {sum(r['rounds'][1:])} "
        f"| {r['accepted']} ({u['map_closures']} / {u['proximity']}) "
        f"| {100 * r['recall']:.0f} % ({100 * r['recall_places']:.0f} %) | {r['false']} "
        f"| {r['ate_before']:.3f} -> {r['ate_after']:.3f} "
        f"| {100 * (1 - r['ate_after'] / r['ate_before']):.0f} % | {r['seconds']:.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--towns", default=",".join(TOWNS), help="comma-separated town names")
    parser.add_argument("--drift", type=float, default=0.03, help="injected yaw drift, deg per m")
    parser.add_argument("--extra", type=float, default=40.0, help="m driven past one route length")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    names = [n.strip() for n in args.towns.split(",") if n.strip()]
    results = {}
    for name in names:
        results[name] = run_town(TOWNS[name][1], args.extra, args.drift, args.seed)
        # Each town's rows as soon as it is done: a long run that stops still leaves them.
        print(
            f"# {name}: done in {results[name]['wall_s']:.0f} s; missed revisits (map ids): "
            f"clean {results[name]['clean']['missed']}, drift {results[name]['drift']['missed']}\n"
            f"{_row(name, results[name], 'clean')}\n{_row(name, results[name], 'drift')}",
            file=sys.stderr,
            flush=True,
        )
    print(f"machine: {machine()}")
    print(f"command: python {' '.join(sys.argv)}\n")
    print("| town | what differs |\n|---|---|")
    for name in names:
        print(f"| {name} | {TOWNS[name][0]} |")
    header = (
        "| town | scans / route | local maps | revisits | candidates (map_closures / proximity) "
        "| verified (mc / prox) | of them in round 2 | closures used (mc / prox) "
        "| recall (map_closures alone) | false used | ATE m: odometry -> smoothed | ATE cut | loop detection s |"
    )
    for case, title in (
        ("clean", "KISS-ICP odometry as it is"),
        ("drift", f"odometry with {args.drift} deg/m of injected yaw drift"),
    ):
        print(f"\n{title}:\n\n{header}\n|" + "---|" * 13)
        for name in names:
            print(_row(name, results[name], case))


if __name__ == "__main__":
    main()
