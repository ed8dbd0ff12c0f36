"""Ouster .pcap (+ metadata JSON) and .osf captures written with ouster-sdk from simulated
scans: read back, shown by `staticmap info`, and run through `staticmap poses` and `build`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip(
    "ouster.sdk",
    reason="the Ouster reader needs ouster-sdk (pip install --no-deps ouster-sdk more-itertools)",
)

from ouster_capture import PERIOD_NS, write_capture  # noqa: E402

from staticmap.cli import app  # noqa: E402
from staticmap.datasets import open_sequence  # noqa: E402
from staticmap.errors import DataError  # noqa: E402

FRAMES = 8
START_NS = 1_700_000_000_000_000_000


@pytest.fixture(scope="module")
def sim_scans(simulated_scans):
    return simulated_scans(FRAMES, beams=64, columns=512)


@pytest.fixture(scope="module")
def captures(sim_scans, tmp_path_factory):
    root = tmp_path_factory.mktemp("ouster")
    return {
        suffix: write_capture(root / f"drive.{suffix}", sim_scans, START_NS)
        for suffix in ("pcap", "osf")
    }


@pytest.mark.parametrize("suffix", ["pcap", "osf"])
def test_capture_round_trip(captures, sim_scans, suffix):
    sequence = open_sequence(captures[suffix])
    assert sequence.format == f"ouster-{suffix}" and len(sequence) == FRAMES
    np.testing.assert_allclose(
        sequence.timestamps - START_NS * 1e-9, [s.timestamp for s in sim_scans], atol=1e-6
    )
    scan, original = sequence[3], sim_scans[3]
    assert len(scan) > 0.5 * len(original)
    # Each point sits on its pixel's beam at the original range: within the 0.6 degree
    # binning of the original directions.
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(original.points).query(scan.points)
    ranges = np.linalg.norm(scan.points, axis=1)
    assert np.median(distance / ranges) < np.deg2rad(0.6)
    assert scan.times.min() == 0.0 and scan.times.max() < PERIOD_NS * 1e-9
    assert 0.0 <= scan.intensity.min() and scan.intensity.max() <= 1.0


def test_pcap_needs_its_metadata(captures, tmp_path):
    lonely = tmp_path / "lonely.pcap"
    lonely.write_bytes(captures["pcap"].read_bytes())
    with pytest.raises(DataError, match=r"lonely\.pcap: needs the sensor's metadata JSON"):
        open_sequence(lonely)


@pytest.mark.parametrize("suffix", ["pcap", "osf"])
def test_info_poses_and_build_on_a_capture(captures, sim_scans, tmp_path, suffix):
    runner = CliRunner()
    result = runner.invoke(app, ["info", str(captures[suffix]), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["scans"] == FRAMES and info["scans_with_point_times"] == FRAMES
    assert {"RANGE", "REFLECTIVITY"} <= {f["name"] for f in info["fields"]}
    result = runner.invoke(app, ["poses", str(captures[suffix]), "--out", str(tmp_path / "p")])
    assert result.exit_code == 0, result.output
    from staticmap.io.kitti import read_kitti_poses

    poses = read_kitti_poses(tmp_path / "p" / "poses.txt")
    truth = np.stack([s.pose for s in sim_scans])
    truth = np.linalg.inv(truth[0]) @ truth
    # The simulated drive starts from standstill, where KISS-ICP on the simulator's own scans
    # is off by up to 0.4 m over these 8 scans: a loose bound that a wrong frame would break.
    assert poses.shape == (FRAMES, 4, 4) and np.isfinite(poses).all()
    assert np.linalg.norm(poses[-1, :3, 3] - truth[-1, :3, 3]) < 1.0
    result = runner.invoke(
        app, ["build", str(captures[suffix]), "--out", str(tmp_path / "map"), "--labeler", "none"]
    )
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "map" / "report.json").read_text())["frames"] == FRAMES
