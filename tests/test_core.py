import numpy as np
import pytest

from mambamos.files.atomic import atomic_open
from mambamos.labels import is_moving, semantic
from staticmap import DataError, Scan
from staticmap.output_folder import output_folder


def test_scan_casts_and_checks_lengths():
    scan = Scan(points=np.zeros((5, 3)), intensity=np.ones(5), labels=np.arange(5) | (7 << 16))
    assert scan.points.dtype == np.float32 and scan.labels.dtype == np.uint32
    assert list(semantic(scan.labels)) == [0, 1, 2, 3, 4]
    with pytest.raises(DataError, match="labels has 4 entries for 5 points"):
        Scan(points=np.zeros((5, 3)), labels=np.zeros(4))


def test_scan_select_and_world_points():
    pose = np.eye(4)
    pose[:3, 3] = [1, 2, 3]
    scan = Scan(points=np.eye(3), intensity=np.array([0.1, 0.2, 0.3]), pose=pose)
    kept = scan.select(np.array([True, False, True]))
    assert len(kept) == 2 and np.allclose(kept.intensity, [0.1, 0.3])
    assert np.allclose(kept.world_points(), [[2, 2, 3], [1, 2, 4]])


def test_moving_labels():
    labels = np.array([9, 10, 251, 252, 259, 260, 252 | (3 << 16)], dtype=np.uint32)
    assert list(is_moving(labels)) == [False, False, True, True, True, False, True]
    assert semantic(labels)[-1] == 252


def test_atomic_open_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_open(target) as handle:
            handle.write("half")
            raise RuntimeError("interrupted")
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_output_folder_is_all_or_nothing(tmp_path):
    target = tmp_path / "seq"
    with pytest.raises(KeyboardInterrupt):
        with output_folder(target) as partial:
            (partial / "a.bin").write_bytes(b"x")
            raise KeyboardInterrupt
    assert not target.exists() and list(tmp_path.iterdir()) == []
    with output_folder(target) as partial:
        (partial / "a.bin").write_bytes(b"x")
    assert (target / "a.bin").read_bytes() == b"x"
    with pytest.raises(DataError, match="not empty"):
        with output_folder(target):
            pass


def test_atomic_writes_get_the_usual_file_mode(tmp_path):
    import os

    from mambamos.files.atomic import write_text

    write_text(tmp_path / "a.txt", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask
