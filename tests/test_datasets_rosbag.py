"""ROS 1 / ROS 2 (sqlite3, MCAP) bags: written with rosbags' writers from simulated scans, then
read back, shown by `staticmap info`, and run through `staticmap poses` and `staticmap build`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("rosbags", reason="the ROS bag reader needs rosbags (pip install '.[ros]')")

from staticmap.cli import app  # noqa: E402
from staticmap.datasets import open_sequence  # noqa: E402
from staticmap.datasets.rosbag_writer import pointcloud2, write_rosbag  # noqa: E402
from staticmap.errors import DataError  # noqa: E402
from staticmap.scan import Scan  # noqa: E402

FRAMES = 8
START = 1.7e9  # header stamps in 2023, as a real recording has
KINDS = {"ros1": "drive.bag", "sqlite3": "drive_sqlite3", "mcap": "drive_mcap"}


def azimuth_times(points: np.ndarray, period: float = 0.1) -> np.ndarray:
    """Per-point times of a spinning sensor: the fraction of the turn, in seconds."""
    azimuth = np.arctan2(points[:, 1], points[:, 0])
    return (azimuth + np.pi) / (2 * np.pi) * period


@pytest.fixture(scope="module")
def sim_scans(simulated_scans):
    return simulated_scans(FRAMES, beams=16, columns=360)


@pytest.fixture(scope="module")
def bags(sim_scans, tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {
        kind: write_rosbag(root / name, sim_scans, kind=kind, stamp_offset=START)
        for kind, name in KINDS.items()
    }


def small_scans(count: int = 3) -> list[Scan]:
    rng = np.random.default_rng(0)
    scans = []
    for k in range(count):
        points = rng.normal(size=(200, 3)) * 10
        scans.append(
            Scan(
                points=points,
                index=k,
                timestamp=0.1 * k,
                intensity=rng.uniform(0, 1, 200),
                times=azimuth_times(points),
            )
        )
    return scans


@pytest.mark.parametrize("kind", list(KINDS))
@pytest.mark.parametrize("time_field", ["time", "t", "timestamp", "offset_time"])
def test_fields_round_trip_in_every_driver_convention(tmp_path, kind, time_field):
    scans = small_scans()
    bag = write_rosbag(
        tmp_path / KINDS[kind], scans, kind=kind, time_field=time_field, stamp_offset=START
    )
    sequence = open_sequence(bag)
    assert sequence.format == ("rosbag1" if kind == "ros1" else "rosbag2") and len(sequence) == 3
    np.testing.assert_allclose(sequence.timestamps, START + np.array([0.0, 0.1, 0.2]), atol=1e-6)
    for original, scan in zip(scans, sequence):
        np.testing.assert_allclose(scan.points, original.points, atol=1e-6)
        np.testing.assert_allclose(scan.intensity, original.intensity, atol=1e-6)
        # float32 seconds (Velodyne) and whole nanoseconds (Ouster, Livox) are exact to 1e-6 s;
        # float64 epoch seconds (Hesai) to about 1e-6 s.
        np.testing.assert_allclose(scan.times, original.times, atol=2e-6)
    assert [f["name"] for f in sequence.describe()["fields"]] == [
        "x",
        "y",
        "z",
        "intensity",
        time_field,
    ]


def test_raw_mcap_and_db3_files_open_without_their_folder(bags):
    for kind, suffix in (("mcap", ".mcap"), ("sqlite3", ".db3")):
        (storage,) = bags[kind].glob(f"*{suffix}")
        assert len(open_sequence(storage)) == FRAMES


@pytest.mark.parametrize("kind", list(KINDS))
def test_livox_custom_msg(tmp_path, kind):
    scans = small_scans(2)
    bag = write_rosbag(tmp_path / KINDS[kind], scans, kind=kind, livox=True, stamp_offset=START)
    sequence = open_sequence(bag)
    assert sequence.msgtype == "livox_ros_driver2/msg/CustomMsg"
    scan = sequence[1]
    np.testing.assert_allclose(scan.points, scans[1].points, atol=1e-6)
    np.testing.assert_allclose(scan.times, scans[1].times, atol=1e-9 + 1e-6)
    np.testing.assert_allclose(scan.intensity, scans[1].intensity, atol=1 / 255)


def write_two_topics(path, scans):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    msgtype = "sensor_msgs/msg/PointCloud2"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic in ("/front/points", "/rear/points"):
            connection = writer.add_connection(topic, msgtype, typestore=typestore)
            for scan in scans:
                stamp = int((START + scan.timestamp) * 1e9)
                message = pointcloud2(typestore, scan, stamp, "lidar", "t")
                writer.write(connection, stamp, typestore.serialize_cdr(message, msgtype))
    return path


def test_several_topics_need_a_choice_listing_them(tmp_path):
    bag = write_two_topics(tmp_path / "two", small_scans(2))
    with pytest.raises(
        DataError,
        match=r"2 point-cloud topics; choose one with --topic: "
        r"/front/points \(sensor_msgs/msg/PointCloud2, 2 messages\), /rear/points",
    ):
        open_sequence(bag)
    assert open_sequence(bag, topic="/rear/points").topic == "/rear/points"
    with pytest.raises(DataError, match=r"no point-cloud topic '/top' in the bag"):
        open_sequence(bag, topic="/top")
    result = CliRunner().invoke(app, ["info", str(bag), "--topic", "/front/points", "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["topic"] == "/front/points" and set(info["topics"]) == {
        "/front/points",
        "/rear/points",
    }


def test_a_bag_without_point_clouds_names_its_topics(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS1_NOETIC)
    msgtype = "std_msgs/msg/String"
    with Writer(tmp_path / "chat.bag") as writer:
        connection = writer.add_connection("/chatter", msgtype, typestore=typestore)
        message = typestore.types[msgtype](data="hello")
        writer.write(connection, 1, typestore.serialize_ros1(message, msgtype))
    with pytest.raises(
        DataError,
        match=r"chat\.bag: no sensor_msgs/PointCloud2 or Livox "
        r"CustomMsg topic in the bag \(topics: /chatter \(std_msgs/msg/String",
    ):
        open_sequence(tmp_path / "chat.bag")
    with pytest.raises(FileExistsError):
        write_rosbag(tmp_path / "chat.bag", small_scans(1), kind="ros1")


def test_random_access_matches_streaming(bags):
    sequence = open_sequence(bags["ros1"])
    streamed = [scan.points for scan in sequence]
    for index in (5, 2, 2, 7, 0, 1):
        np.testing.assert_array_equal(sequence[index].points, streamed[index])


def test_per_point_times_reach_kiss_icp_deskew(tmp_path, sim_scans):
    from staticmap.poses.odometry import Odometry
    from staticmap.poses.odometry_config import OdometryConfig, derive_config

    timed = [
        Scan(
            points=s.points,
            index=s.index,
            timestamp=s.timestamp,
            intensity=s.intensity,
            times=azimuth_times(s.points),
        )
        for s in sim_scans[:3]
    ]
    sequence = open_sequence(
        write_rosbag(tmp_path / "timed", timed, kind="mcap", time_field="t", stamp_offset=START)
    )
    config = derive_config(OdometryConfig(), [sequence[0]])
    odometry = Odometry(config)
    seen = []
    deskew = odometry._deskewer.preprocess

    def spy(points, times, delta):
        seen.append(np.asarray(times).copy())
        return deskew(points, times, delta)

    odometry._deskewer.preprocess = spy
    frames = [odometry.register(scan) for scan in sequence]
    assert len(seen) == 2  # every scan after the first is deskewed
    for times, scan, frame in zip(seen, list(sequence)[1:], frames[1:]):
        np.testing.assert_allclose(times, scan.times[frame.mask], atol=1e-9)


@pytest.mark.parametrize("kind", list(KINDS))
def test_info_lists_topics_scans_and_fields(bags, kind):
    result = CliRunner().invoke(app, ["info", str(bags[kind])])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert "/points" in text and "sensor_msgs/msg/PointCloud2" in text
    assert "x f4, y f4, z f4, intensity f4" in text and f"{FRAMES}" in text


# over 6 s each: the default run builds from one kind of bag (the readers' tests cover the rest)
@pytest.mark.parametrize(
    "kind", [k if k == "ros1" else pytest.param(k, marks=pytest.mark.slow) for k in KINDS]
)
def test_poses_and_build_on_a_bag(bags, sim_scans, tmp_path, kind):
    runner = CliRunner()
    result = runner.invoke(app, ["poses", str(bags[kind]), "--out", str(tmp_path / "poses")])
    assert result.exit_code == 0, result.output
    from staticmap.io.kitti import read_kitti_poses

    poses = read_kitti_poses(tmp_path / "poses" / "poses.txt")
    truth = np.stack([s.pose for s in sim_scans])
    truth = np.linalg.inv(truth[0]) @ truth
    travelled = np.linalg.norm(truth[-1, :3, 3])
    assert np.linalg.norm(poses[-1, :3, 3] - truth[-1, :3, 3]) < 0.1 * travelled + 0.1
    result = runner.invoke(
        app, ["build", str(bags[kind]), "--out", str(tmp_path / "map"), "--labeler", "none"]
    )
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "map" / "report.json").read_text())
    assert report["frames"] == FRAMES and report["raw_points"] > 0
    assert report["sequence"] == str(bags[kind])
