"""Drives the constant-velocity prediction cannot follow (issue 29 item 4): a hand-held sensor at
2 Hz swept 10-45 degrees between scans, and a 32-beam street drive at 2 Hz that starts at 10 m/s.

Each drive is simulated in memory (``carry: handheld`` and ``start_speed``; seeds no training or
benchmark drive uses) and goes through ``estimate_poses`` with the default settings. Prints the
turn and step between scans, ATE rmse / max (evo's definitions) of the odometry and of the final
poses, and what the registration said: reseeded, poor, jump and unconverged scans (each named in
a warning during the run) and the fit.

Run:  python benchmarks/check_hard_motion.py [--frames 30] [--columns 1024] [--drives handheld street]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import numpy as np
from _common import machine

DRIVES = {
    "handheld": (
        "hand-held OS1-64 at 2 Hz, walking, swept to and fro",
        {
            "seed": 51,
            "rate_hz": 2.0,
            "speed": 1.4,
            "carry": "handheld",
            "sensor": {"model": "os1-64", "height": 1.5},
        },
    ),
    "street": (
        "HDL-32 street drive at 2 Hz, under way at 10 m/s from the first scan",
        {
            "seed": 52,
            "rate_hz": 2.0,
            "speed": 10.0,
            "start_speed": 10.0,
            "sensor": {"model": "hdl-32e"},
        },
    ),
}


def simulated(name: str, frames: int, columns: int):
    from staticmap.simulation import SimulationConfig, simulate

    settings = dict(DRIVES[name][1])
    settings["sensor"] = {**settings["sensor"], "columns": columns, "sweep": "snapshot"}
    return simulate(SimulationConfig(frames=frames, **settings))


def motion(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per step: the turn (degrees) and the distance (m) between consecutive poses."""
    delta = np.einsum("nji,njk->nik", poses[:-1, :3, :3], poses[1:, :3, :3])
    turn = np.degrees(np.arccos(np.clip((np.trace(delta, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return turn, np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)


class _Warnings(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--drives", nargs="+", choices=sorted(DRIVES), default=sorted(DRIVES))
    args = parser.parse_args()
    from staticmap.poses.pipeline import PosesConfig, estimate_poses
    from staticmap.poses.trajectory import trajectory_error

    print(f"machine: {machine()}")
    print(f"command: python benchmarks/check_hard_motion.py {' '.join(sys.argv[1:])}")
    print(
        "| drive | scans | turn deg median / max | step m median / max | ATE odometry rmse / max cm "
        "| ATE final rmse / max cm | reseeded | poor / jump / unconverged | fit median / min "
        "| warnings | s |"
    )
    print("|---|---:|---|---|---|---|---|---|---|---:|---:|")
    for name in args.drives:
        sequence = simulated(name, args.frames, args.columns)
        truth = np.asarray(sequence.poses)
        turn, step = motion(truth)
        scans = [sequence[i] for i in range(len(sequence))]  # simulated once, outside the timing

        class _Scans(list):
            poses, path = truth, sequence.path

        warnings = _Warnings()
        logging.getLogger("staticmap").addHandler(warnings)
        start = time.perf_counter()
        result = estimate_poses(_Scans(scans), PosesConfig(), progress=False)
        seconds = time.perf_counter() - start
        logging.getLogger("staticmap").removeHandler(warnings)
        odometry = trajectory_error(result.odometry.poses, truth)
        final = trajectory_error(result.poses, truth)
        report = result.odometry.registration()
        print(
            f"| {DRIVES[name][0]} | {len(truth)} | {np.median(turn):.1f} / {turn.max():.1f} "
            f"| {np.median(step):.2f} / {step.max():.2f} "
            f"| {odometry.ate_rmse * 100:.1f} / {odometry.ate_max * 100:.1f} "
            f"| {final.ate_rmse * 100:.1f} / {final.ate_max * 100:.1f} "
            f"| {report['reseeded_scans']} | {report['poor_scans']} / {report['jump_scans']} / "
            f"{report['unconverged_scans']} | {report['fit_median']} / {report['fit_min']} "
            f"| {len(warnings.messages)} | {seconds:.1f} |",
            flush=True,
        )
        for message in warnings.messages:
            print(f"  warning: {message}")


if __name__ == "__main__":
    main()
