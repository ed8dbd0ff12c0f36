"""Reader of Ouster captures: ``.pcap`` with the sensor's metadata ``.json``, and ``.osf``,
with ``ouster-sdk`` (1.x API: ``open_source`` and LidarFrame).

ouster-sdk pins click < 8.2 (typer needs >= 8.2.1) and rosbags == 0.9.23, so it cannot share an
environment with staticmap through pip's resolver; install it without its pins
(``pip install --no-deps ouster-sdk more-itertools``: reading needs only those two).

Points come from the sensor's own XYZ lookup table (metres, sensor frame), one per pixel with
a return (range > 0), rows then columns. Intensity is REFLECTIVITY / 255 (clipped at 1).
Each point's time is its column's timestamp, relative to the scan timestamp (the first valid
column), so kiss-icp deskews Ouster scans column by column.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.datasets.base import ScanSequence, drop_non_finite
from staticmap.errors import DataError
from staticmap.scan import Scan

INSTALL = "pip install --no-deps ouster-sdk more-itertools"


def find_metadata(pcap: Path) -> Path:
    """The metadata JSON of a pcap: same name with .json, else the only .json beside it."""
    same = pcap.with_suffix(".json")
    if same.exists():
        return same
    candidates = sorted(pcap.parent.glob("*.json"))
    if len(candidates) == 1:
        return candidates[0]
    found = ", ".join(p.name for p in candidates) or "none"
    raise DataError(
        pcap,
        f"needs the sensor's metadata JSON: put it beside the capture as "
        f"{same.name} (JSON files there: {found})",
    )


class OusterSequence(ScanSequence):
    """The scans of the first sensor of an Ouster pcap or OSF file."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            from ouster.sdk import core, open_source
        except ImportError:
            raise DataError(
                self.path, f"reading Ouster captures needs ouster-sdk: {INSTALL}"
            ) from None
        self.format = f"ouster-{self.path.suffix[1:]}"
        options = {"meta": [str(find_metadata(self.path))]} if self.path.suffix == ".pcap" else {}
        try:
            self._source = open_source(str(self.path), sensor_idx=0, index=True, **options)
        except Exception as error:  # the SDK raises its own exception types (SourceURLException)
            raise DataError(self.path, f"ouster-sdk cannot open it ({error})") from None
        self.info = self._source.sensor_info[0]
        self._core = core
        self._xyz = core.XYZLut(self.info)
        self._count = len(self._source)
        self._cursor, self._next = None, -1
        if self._count == 0:
            raise DataError(self.path, "no complete scan in the capture")
        self.timestamps = (
            np.array([self._stamp_ns(self._frame(k)) for k in range(self._count)], dtype=np.float64)
            * 1e-9
        )

    def _frame(self, index: int):
        """Frame ``index``: streamed on when read in order, else from a slice starting there
        (``source[i]`` of an OSF returned the wrong frame in ouster-sdk 1.0.1; slices do not)."""
        if self._cursor is None or index != self._next:
            self._cursor = iter(self._source[index:])
        frame = next(self._cursor)[0]
        self._next = index + 1
        if frame is None:
            raise DataError(self.path, "no scan of the sensor in this frame set", index)
        return frame

    @staticmethod
    def _stamp_ns(frame) -> int:
        return int(frame.timestamp[frame.get_first_valid_column()])

    def __len__(self) -> int:
        return self._count

    def describe(self) -> dict:
        """What ``staticmap info`` shows beyond the scans: the sensor and its fields."""
        fields = [
            {"name": name, "type": str(self._frame(0).field(name).dtype), "count": 1}
            for name in self._frame(0).fields
        ]
        return {
            "sensor": f"{self.info.prod_line} {self.info.config.lidar_mode}",
            "serial": str(self.info.sn),
            "fields": fields,
        }

    def _read(self, index: int) -> Scan:
        core = self._core
        frame = self._frame(index)
        ranges = frame.field(core.ChanField.RANGE)
        stamps = np.asarray(frame.timestamp, dtype=np.int64)
        valid = (ranges > 0) & (stamps > 0)[None, :]
        xyz = self._xyz(ranges)[valid]
        stamp = self._stamp_ns(frame)
        columns = np.broadcast_to(stamps[None, :], ranges.shape)[valid]
        intensity = None
        if core.ChanField.REFLECTIVITY in frame.fields:
            reflectivity = frame.field(core.ChanField.REFLECTIVITY)[valid].astype(np.float32)
            intensity = np.clip(reflectivity / 255.0, 0.0, 1.0)
        scan = Scan(
            points=xyz,
            index=index,
            timestamp=stamp * 1e-9,
            intensity=intensity,
            times=(columns - stamp).astype(np.float64) * 1e-9,
            source=self.path,
        )
        return drop_non_finite(scan)


def open_ouster(path: Path) -> OusterSequence:
    return OusterSequence(path)
