"""The online mapper's sensor-frame work: each scan's pose (KISS-ICP) and ground masks, in a
process of its own or in the caller's.

kiss-icp's registration and Patchwork++ hold the GIL for their whole call (measured: a Python
thread beside kiss-icp's ``align`` ran 3 % of its time), so a thread does not take them off
the core that integrates and casts the scans. ``SensorProcess`` runs them in a spawned process:
``submit`` sends the cropped scan (points and per-point times: a few MB through a pipe),
``result`` waits for its pose and masks, and between the two the mapper integrates the scan
before. ``SensorSide`` is the same work in the caller's process (``online.sensor_process``
off, or nothing to compute). Both give the same numbers to rounding: the same code on the same
input (the child's BLAS on one thread may round a product differently, 1e-17 in a pose).

The process's warnings (a poor registration, a jump) come back with each result and are
logged in the caller's process under their own logger names.
"""

from __future__ import annotations

import logging
import multiprocessing
import pickle
from dataclasses import dataclass

import numpy as np

from staticmap.blas import one_blas_thread_env
from staticmap.pipeline.ground import GroundConfig
from staticmap.pipeline.spawn_main import main_script_hidden
from staticmap.poses.odometry_config import OdometryConfig
from staticmap.scan import Scan


@dataclass
class SensorResult:
    """One scan's odometry pose (None with given poses) and ground masks (None: no ground)."""

    pose: np.ndarray | None
    ground: np.ndarray | None
    near: np.ndarray | None


class SensorSide:
    """Odometry (``odometry`` config given) and ground segmentation (``ground`` given), here."""

    def __init__(self, odometry: OdometryConfig | None, ground: GroundConfig | None):
        from staticmap.pipeline.ground import GroundSegmenter

        self.odometry = None
        if odometry is not None:
            from staticmap.poses.odometry import Odometry

            self.odometry = Odometry(odometry)
        self.ground = None if ground is None else GroundSegmenter(ground)
        self._result: SensorResult | None = None

    def compute(self, scan: Scan) -> SensorResult:
        pose = None if self.odometry is None else self.odometry.register(scan).pose
        ground = near = None
        if self.ground is not None:
            ground = self.ground(scan.points)
            near = self.ground.near_ground(scan.points, ground)
        return SensorResult(pose, ground, near)

    def submit(self, scan: Scan) -> None:
        self._result = self.compute(scan)

    def result(self) -> SensorResult:
        result, self._result = self._result, None
        if result is None:
            raise RuntimeError("result() without a scan submitted")
        return result

    def close(self) -> None:
        pass


class _Records(logging.Handler):
    """The worker's log records at INFO and above, kept to go back with the next result."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.kept: list[tuple[str, int, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.kept.append((record.name, record.levelno, record.getMessage()))


def _serve(connection, odometry: OdometryConfig | None, ground: GroundConfig | None) -> None:
    """The process's loop: a scan in, its ``SensorResult`` and log records out; None ends it."""
    records = _Records()
    logging.getLogger("staticmap").addHandler(records)
    logging.getLogger("staticmap").setLevel(logging.INFO)
    try:
        side = SensorSide(odometry, ground)
        while (scan := connection.recv()) is not None:
            result = side.compute(scan)
            connection.send(("ok", result, records.kept))
            records.kept = []
    except (EOFError, KeyboardInterrupt):
        return
    except Exception as error:  # noqa: BLE001 - it goes back to the caller, who raises it
        try:
            connection.send(("error", error, records.kept))
        except (TypeError, AttributeError, pickle.PicklingError):  # an error that cannot go
            connection.send(("error", RuntimeError(f"{type(error).__name__}: {error}"), []))


class SensorProcess:
    """``SensorSide``'s work in a spawned process: ``submit`` a scan, later ``result``."""

    def __init__(self, odometry: OdometryConfig | None, ground: GroundConfig | None):
        context = multiprocessing.get_context("spawn")  # no forked torch
        self._connection, child = context.Pipe()
        arguments = (child, odometry, ground)
        self._process = context.Process(
            target=_serve, name="staticmap-online-sensor", daemon=True, args=arguments
        )
        with one_blas_thread_env(), main_script_hidden(arguments[1:]):
            self._process.start()
        child.close()
        self._submitted = 0

    def submit(self, scan: Scan) -> None:
        light = Scan(scan.points, scan.index, scan.timestamp, times=scan.times, source=scan.source)
        self._connection.send(light)
        self._submitted += 1

    def result(self) -> SensorResult:
        if self._submitted == 0:
            raise RuntimeError("result() without a scan submitted")
        try:
            status, payload, records = self._connection.recv()
        except EOFError as error:
            raise RuntimeError("the online mapper's sensor process ended") from error
        self._submitted -= 1
        for name, level, message in records:
            logging.getLogger(name).log(level, "%s", message)
        if status == "error":
            raise payload
        return payload

    def close(self) -> None:
        """Ends the process (a scan still in it is dropped); again: nothing."""
        if self._connection.closed:
            return
        if self._process.is_alive():
            try:
                self._connection.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=5)
            if self._process.is_alive():
                self._process.terminate()
        self._connection.close()


def sensor_side(
    odometry: OdometryConfig | None, ground: GroundConfig | None, process: bool
) -> SensorSide | SensorProcess:
    """A ``SensorProcess`` where asked and there is work for it, else a ``SensorSide``."""
    if process and (odometry is not None or ground is not None):
        return SensorProcess(odometry, ground)
    return SensorSide(odometry, ground)
