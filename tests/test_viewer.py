"""``staticmap view``: the removed points found from the two maps, the picture without a display."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.errors import DataError, StaticMapError
from staticmap.io.kitti import write_kitti_poses
from staticmap.io.ply import write_ply
from staticmap.viewer import find_build, load_map_view, removed_points


def test_the_removed_points_are_the_raw_ones_the_static_map_lacks_duplicates_too():
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 4, (3000, 3)).astype(np.float32)  # many exact duplicates
    kept = rng.random(3000) < 0.8
    removed = removed_points(raw, raw[kept])
    assert removed.sum() == (~kept).sum()
    assert Counter(map(tuple, raw[removed])) == Counter(map(tuple, raw[~kept]))
    points = rng.normal(size=(50_000, 3)).astype(np.float32)  # distinct: exactly the flags
    np.testing.assert_array_equal(
        removed_points(points, points[kept.repeat(17)[:50_000]]), ~kept.repeat(17)[:50_000]
    )
    assert removed_points(points, points[:0]).all()
    with pytest.raises(DataError, match="different builds"):
        removed_points(points[:10], points[10:20])


def fake_build(folder, rng=None):
    """A build's folder: a street of kept points, a car of removed ones, a straight path."""
    rng = rng or np.random.default_rng(1)
    ground = np.c_[rng.uniform(-20, 20, (20000, 2)), rng.uniform(-0.1, 0.1, 20000)]
    car = np.c_[
        rng.uniform(4, 8, (2000, 1)), rng.uniform(-1, 1, (2000, 1)), rng.uniform(0, 1.5, (2000, 1))
    ]
    raw = np.concatenate([ground, car]).astype(np.float32)
    static = raw[:20000]
    folder.mkdir(parents=True)
    for name, points in (("raw_map.ply", raw), ("static_map.ply", static)):
        write_ply(
            folder / name,
            {
                "x": points[:, 0],
                "y": points[:, 1],
                "z": points[:, 2],
                "intensity": np.zeros(len(points), np.float32),
            },
        )
    poses = np.repeat(np.eye(4)[None], 10, axis=0)
    poses[:, 0, 3] = np.linspace(-15, 15, 10)
    write_kitti_poses(folder / "poses.txt", poses)
    return folder


def test_view_save_draws_the_map_without_a_display(tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.delenv("DISPLAY", raising=False)
    out = fake_build(tmp_path / "demo" / "map")
    picture = tmp_path / "view.png"
    result = CliRunner().invoke(app, ["view", str(tmp_path / "demo"), "--save", str(picture)])
    assert result.exit_code == 0, result.output
    image = np.asarray(Image.open(picture).convert("RGB")).astype(int)
    red = (image[..., 0] > 150) & (image[..., 1] < 100) & (image[..., 2] < 100)
    blue = (image[..., 2] > 120) & (image[..., 0] < 80)
    grey = (abs(image[..., 0] - image[..., 1]) < 8) & (image[..., 0] < 235)
    assert red.sum() > 500 and blue.sum() > 100 and grey.sum() > 5000
    static = tmp_path / "static.png"
    assert (
        CliRunner()
        .invoke(app, ["view", str(out), "--save", str(static), "--show", "static"])
        .exit_code
        == 0
    )
    image = np.asarray(Image.open(static).convert("RGB")).astype(int)
    red = (image[..., 0] > 150) & (image[..., 1] < 100) & (image[..., 2] < 100)
    assert red.sum() < 50  # the legend's marker at most


def test_the_scene_holds_the_raw_map_the_removed_flags_and_the_path(tmp_path):
    scene = load_map_view(fake_build(tmp_path / "run"))
    assert len(scene.points) == 22000 and scene.removed.sum() == 2000
    assert not scene.removed[:20000].any() and len(scene.path) == 10
    assert len(scene.static) == 20000


def test_view_errors_are_one_line_and_early(tmp_path, monkeypatch):
    with pytest.raises(DataError, match="not a folder"):
        find_build(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no raw_map.ply here"):
        find_build(tmp_path / "empty")
    out = fake_build(tmp_path / "run")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = CliRunner().invoke(app, ["view", str(out)])
    assert isinstance(result.exception, StaticMapError)
    assert "--save view.png" in str(result.exception)
    result = CliRunner().invoke(app, ["view", str(out), "--save", str(tmp_path / "v.jpg")])
    assert isinstance(result.exception, DataError) and "PNG" in str(result.exception)


def test_the_window_keys_toggle_raw_static_removed_and_the_path(monkeypatch):
    """The interactive window without a display: open3d's visualizer replaced by a recorder
    whose ``run`` presses the keys; what is on screen after each key is the documented view."""
    import open3d as o3d

    from staticmap.viewer import MapView
    from staticmap.viewer_window import show_window

    class Recorder:
        def __init__(self):
            self.shown, self.callbacks, self.seen = [], {}, []
            self.options = type("Options", (), {"point_size": 1.0})()

        def create_window(self, **kwargs):
            return True

        def add_geometry(self, geometry, reset_bounding_box=True):
            self.shown.append(geometry)

        def remove_geometry(self, geometry, reset_bounding_box=True):
            self.shown.remove(geometry)

        def get_render_option(self):
            return self.options

        def register_key_callback(self, key, callback):
            self.callbacks[chr(key)] = callback

        def run(self):
            for key in "231PP":
                self.callbacks[key](self)
                self.seen.append((key, {type(g).__name__ + str(len(g.points)) for g in self.shown}))

        def destroy_window(self):
            self.destroyed = True

    recorder = Recorder()
    monkeypatch.setattr(o3d.visualization, "VisualizerWithKeyCallback", lambda: recorder)
    points = np.arange(30, dtype=np.float32).reshape(10, 3)
    removed = np.r_[np.ones(3, bool), np.zeros(7, bool)]
    path = np.c_[np.arange(4.0), np.zeros(4), np.zeros(4)]
    show_window(MapView(points, removed, path), "test")
    static, gone, line = "PointCloud7", "PointCloud3", "LineSet4"
    assert dict(recorder.seen[:3]) == {
        "2": {static, line},  # the static map
        "3": {gone, line},  # the removed points
        "1": {static, gone, line},  # the raw map: both
    }
    assert recorder.seen[3] == ("P", {static, gone}) and recorder.seen[4][1] == {static, gone, line}
    assert recorder.destroyed and recorder.options.point_size == 1.5
