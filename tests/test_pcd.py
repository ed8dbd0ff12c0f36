import numpy as np
import pytest

from staticmap import DataError
from staticmap.io.lzf import lzf_decompress
from staticmap.io.pcd import read_pcd, write_pcd
from staticmap.io.ply import read_ply, write_ply


def columns(n=40, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "x": (rng.normal(size=n) * 100).astype(np.float32),
        "y": (rng.normal(size=n) * 100).astype(np.float32),
        "z": rng.normal(size=n).astype(np.float32),
        "intensity": rng.random(n).astype(np.float32),
        "label": rng.integers(0, 2**32, n, dtype=np.uint64).astype(np.uint32),
        "time": rng.random(n) * 0.1,
    }


@pytest.mark.parametrize("data", ["binary", "ascii"])
def test_pcd_round_trip_exact(tmp_path, data):
    cols = columns()
    viewpoint = np.array([1.5, -2.25, 0.125, 0.5, 0.5, -0.5, 0.5])
    write_pcd(tmp_path / "a.pcd", cols, viewpoint=viewpoint, data=data)
    got, vp = read_pcd(tmp_path / "a.pcd")
    assert list(got) == list(cols)
    for name in cols:
        assert got[name].dtype == cols[name].dtype
        np.testing.assert_array_equal(got[name], cols[name])
    np.testing.assert_array_equal(vp, viewpoint)
    only, _ = read_pcd(tmp_path / "a.pcd", fields=("x", "y", "z"))
    assert list(only) == ["x", "y", "z"]


def test_pcd_empty_and_count_fields(tmp_path):
    write_pcd(tmp_path / "e.pcd", {"x": np.zeros(0, np.float32)})
    got, _ = read_pcd(tmp_path / "e.pcd")
    assert got["x"].shape == (0,)
    normals = np.arange(12, dtype=np.float32).reshape(4, 3)
    write_pcd(tmp_path / "n.pcd", {"x": normals[:, 0], "normal": normals})
    got, _ = read_pcd(tmp_path / "n.pcd")
    np.testing.assert_array_equal(got["normal"], normals)


def test_pcd_binary_compressed_from_open3d(tmp_path):
    o3d = pytest.importorskip("open3d")
    rng = np.random.default_rng(1)
    points = np.round(rng.normal(size=(300, 3)), 1)  # repeated values give LZF back references
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    assert o3d.io.write_point_cloud(str(tmp_path / "c.pcd"), cloud, compressed=True)
    assert b"DATA binary_compressed" in (tmp_path / "c.pcd").read_bytes()[:400]
    got, _ = read_pcd(tmp_path / "c.pcd")
    np.testing.assert_array_equal(np.stack([got[a] for a in "xyz"], 1), points.astype(np.float32))


def test_lzf_overlapping_back_reference():
    # literal "ab", then a match of length 6 at distance 2 -> "abababab"
    data = bytes([1]) + b"ab" + bytes([(4 << 5) | 0, 1])
    assert lzf_decompress(data, 8) == b"abababab"
    with pytest.raises(ValueError):
        lzf_decompress(bytes([(4 << 5), 5]), 6)


@pytest.mark.parametrize(
    "header, problem",
    [
        ("VERSION 0.7\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\nDATA binary\n", "no FIELDS line"),
        ("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 2\nDATA binary\n", "3 FIELDS but 2 SIZE"),
        ("FIELDS x y z\nSIZE 4 4 4\nTYPE F Q F\nPOINTS 2\nDATA binary\n", "field 'y' has TYPE Q"),
        ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS two\nDATA binary\n", "POINTS two"),
        ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\n", "no DATA line"),
        (
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nVIEWPOINT 0 0\nDATA ascii\n",
            "VIEWPOINT",
        ),
        (
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA binary\n" + "\0" * 20,
            "truncated PCD data",
        ),
        (
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n4 5\n",
            "truncated PCD data",
        ),
        ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 b 3\n", "unreadable ascii"),
        (
            "FIELDS x\nSIZE 4\nTYPE F\nPOINTS 1\nDATA binary_compressed\n\x09\0\0\0\x04\0\0\0",
            "corrupt",
        ),
        ("FIELDS x\nSIZE 4\nTYPE F\nPOINTS 1\nDATA zip\n", "unsupported PCD DATA 'zip'"),
    ],
)
def test_pcd_bad_header_or_data(tmp_path, header, problem):
    path = tmp_path / "bad.pcd"
    path.write_bytes(header.encode("latin-1"))
    with pytest.raises(DataError, match=problem) as error:
        read_pcd(path, frame=4)
    assert "bad.pcd: frame 4:" in str(error.value)


def test_ply_round_trip_exact_and_errors(tmp_path):
    cols = columns()
    write_ply(tmp_path / "a.ply", cols)
    got = read_ply(tmp_path / "a.ply")
    for name in cols:
        assert got[name].dtype == cols[name].dtype
        np.testing.assert_array_equal(got[name], cols[name])
    write_ply(tmp_path / "e.ply", {"x": np.zeros(0, np.float32)})
    assert read_ply(tmp_path / "e.ply")["x"].shape == (0,)
    raw = (tmp_path / "a.ply").read_bytes()
    (tmp_path / "t.ply").write_bytes(raw[:-10])
    with pytest.raises(DataError, match=r"t\.ply: frame 2: truncated PLY data"):
        read_ply(tmp_path / "t.ply", frame=2)
    (tmp_path / "n.ply").write_bytes(b"not a ply")
    with pytest.raises(DataError, match="not a PLY file"):
        read_ply(tmp_path / "n.ply")


def test_ply_ascii_and_open3d_file(tmp_path):
    text = (
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nend_header\n1 2 3 255\n4.5 5 6 0\n"
    )
    (tmp_path / "a.ply").write_text(text)
    got = read_ply(tmp_path / "a.ply")
    np.testing.assert_array_equal(got["x"], np.array([1, 4.5], np.float32))
    assert got["red"].dtype == np.uint8 and list(got["red"]) == [255, 0]
    o3d = pytest.importorskip("open3d")
    cloud = o3d.t.geometry.PointCloud()
    points = columns()
    xyz = np.stack([points[a] for a in "xyz"], 1)
    cloud.point.positions = o3d.core.Tensor(xyz)
    cloud.point.intensity = o3d.core.Tensor(points["intensity"][:, None])
    o3d.t.io.write_point_cloud(str(tmp_path / "o.ply"), cloud)
    got = read_ply(tmp_path / "o.ply")
    np.testing.assert_array_equal(np.stack([got[a] for a in "xyz"], 1), xyz)
    np.testing.assert_array_equal(got["intensity"], points["intensity"])


@pytest.mark.parametrize("data", ["binary", "ascii"])
def test_pcd_written_in_chunks_has_write_pcd_bytes(tmp_path, data):
    from staticmap.io.pcd_writer import PcdWriter

    cols = columns(n=50)
    cols["pair"] = np.arange(100, dtype=np.int16).reshape(50, 2)
    viewpoint = np.array([1.5, -2.25, 0.125, 0.5, 0.5, -0.5, 0.5])
    write_pcd(tmp_path / "whole.pcd", cols, viewpoint=viewpoint, data=data)
    specs = {name: (c.dtype, 1 if c.ndim == 1 else c.shape[1]) for name, c in cols.items()}
    with PcdWriter(tmp_path / "chunks.pcd", specs, 50, viewpoint, data) as writer:
        for start, stop in [(0, 7), (7, 7), (7, 50)]:  # an empty chunk among them
            writer.write({name: c[start:stop] for name, c in cols.items()})
    assert (tmp_path / "chunks.pcd").read_bytes() == (tmp_path / "whole.pcd").read_bytes()


def test_pcd_writer_short_of_its_count_leaves_no_file(tmp_path):
    from staticmap.io.pcd_writer import PcdWriter

    with (
        pytest.raises(ValueError, match="2 points written, the header says 3"),
        PcdWriter(tmp_path / "short.pcd", {"x": (np.float32, 1)}, 3) as writer,
    ):
        writer.write({"x": np.zeros(2, np.float32)})
    assert list(tmp_path.iterdir()) == []
