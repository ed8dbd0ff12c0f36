"""The per-scan store on disk and the map streamed from it (issue 15: memory bounded by the area)."""

import numpy as np

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.result import map_counts, removal_evidence
from staticmap.integrator.store import ScanStore
from staticmap.io.ply import read_ply, write_ply
from staticmap.pipeline.outputs import write_maps
from tests.test_integrator import wall_scene


def test_store_round_trips_points_ids_and_flags_exactly(tmp_path):
    rng = np.random.default_rng(3)
    store = ScanStore(tmp_path)
    xyz = rng.normal(0, 50, (1000, 3)).astype(np.float32)
    voxel = rng.integers(0, 2**31 - 1, 1000)
    moving = rng.random(1000) < 0.3
    kept = rng.random(1000) < 0.5
    intensity = rng.random(1000).astype(np.float32)
    store.write(7, xyz, voxel, np.array([1.0, 2.0, 3.0]), moving, kept, intensity)
    store.write_log_odds(7, rng.normal(size=1000))
    scan = store.read(7)
    assert scan["points"].dtype == np.float32 and (scan["points"] == xyz).all()
    assert (scan["voxel"] == voxel).all() and (scan["moving_gt"] == moving).all()
    assert (scan["kept"] == np.flatnonzero(kept)).all()
    assert (scan["intensity"] == intensity[kept]).all()
    assert (scan["origin"] == [1.0, 2.0, 3.0]).all()
    # 17 bytes a point and 8 a kept point, plus the .npy headers
    assert store.scan_file(7).stat().st_size <= 17 * 1000 + 256


def test_read_kept_gives_the_kept_rows_of_read(tmp_path):
    rng = np.random.default_rng(4)
    store = ScanStore(tmp_path)
    for index, n in ((0, 1000), (1, 0)):  # an empty scan too
        kept = rng.random(n) < 0.4
        store.write(
            index,
            rng.normal(0, 9, (n, 3)).astype(np.float32),
            rng.integers(0, 99, n),
            np.zeros(3),
            rng.random(n) < 0.5,
            kept,
            rng.random(n).astype(np.float32),
        )
        store.write_log_odds(index, rng.normal(size=n))
        whole, part = store.read(index), store.read_kept(index)
        for name in ("points", "voxel", "log_odds", "moving_gt"):
            assert part[name].dtype == whole[name].dtype
            assert np.array_equal(part[name], whole[name][whole["kept"]])
        assert np.array_equal(part["intensity"], whole["intensity"])


def filled(config, folder):
    integrator = VoxelMapIntegrator(config, folder)
    for k, (origin, points, moving) in enumerate(wall_scene()):
        log_odds = np.where(moving, 5.0, -5.0).astype(np.float32)
        integrator.add_scan(
            k,
            points,
            origin,
            log_odds,
            moving_gt=moving,
            intensity=np.arange(len(points), dtype=np.float32),
        )
    return integrator


def test_cap_keeps_at_most_n_points_a_voxel_and_the_same_voxels(tmp_path):
    capped = filled(IntegratorConfig(max_points_per_voxel=3, use_free_space=False), tmp_path / "a")
    whole = filled(IntegratorConfig(max_points_per_voxel=0, use_free_space=False), tmp_path / "b")
    small, big = capped.result(), whole.result()
    size = capped.config.voxel_size
    keys, counts = np.unique(voxel_keys(small.points, size), return_counts=True)
    assert counts.max() <= 3
    assert (keys == np.unique(voxel_keys(big.points, size))).all()  # no voxel lost
    assert len(small.points) == capped.stored_points < len(big.points)


def test_sub_cells_hold_one_kept_point_each_over_all_scans(tmp_path):
    integrator = filled(
        IntegratorConfig(max_points_per_voxel=0, cap_cells=2, use_free_space=False), tmp_path
    )
    points = integrator.result().points
    size = integrator.config.voxel_size
    half_voxel_keys = voxel_keys(points, size / 2)  # a sub-cell of 2 a side is half a voxel
    assert len(np.unique(half_voxel_keys)) == len(points)  # one point per sub-cell
    _, per_voxel = np.unique(voxel_keys(points, size), return_counts=True)
    assert per_voxel.max() <= 8 and per_voxel.mean() > 1.5  # spread, more than one a voxel


def test_free_space_from_the_store_equals_casting_the_scans_directly(tmp_path):
    config = IntegratorConfig(holdout_every=0)
    integrator = filled(config, tmp_path)
    integrator.integrate_free_space()
    void = integrator.void
    keys = integrator.index.keys_by_id()
    direct = FreeSpace(keys, config)
    for origin, points, _ in wall_scene():
        direct.add_scan(origin, points, voxel_keys(points, config.voxel_size))
    assert (direct.void() == void).all() and void.any()


def test_streamed_map_writes_the_bytes_and_counts_of_the_whole_map(tmp_path):
    integrator = filled(IntegratorConfig(max_points_per_voxel=4), tmp_path / "work")
    integrator.integrate_free_space()
    streamed, whole = integrator.streamed(), integrator.result()
    (tmp_path / "streamed").mkdir()
    write_maps(tmp_path / "streamed", streamed, ["run_id x"])
    for name, mask in (("raw_map", slice(None)), ("static_map", whole.static)):  # today's writer
        xyz = whole.points[mask]
        write_ply(
            tmp_path / f"{name}.ply",
            {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "intensity": whole.intensity[mask]},
            ["run_id x"],
        )
        assert (tmp_path / "streamed" / f"{name}.ply").read_bytes() == (
            tmp_path / f"{name}.ply"
        ).read_bytes()
    counts = map_counts(streamed)
    assert counts["raw_points"] == len(whole.points) == len(read_ply(tmp_path / "raw_map.ply")["x"])
    assert counts["static_points"] == int(whole.static.sum()) > 0
    assert counts["removed_points"] == int(whole.moving.sum()) > 0
    assert {k: counts[k] for k in removal_evidence(whole)} == removal_evidence(whole)


def test_scoring_by_voxels_equals_the_k_d_tree(tmp_path):
    from staticmap.integrator.result import static_points
    from staticmap.metrics import score_map
    from staticmap.pipeline.scoring import score_streamed

    integrator = filled(IntegratorConfig(max_points_per_voxel=2, cap_cells=0), tmp_path)
    integrator.integrate_free_space()
    streamed = integrator.streamed()

    def truth():
        return ((d["points"], d["moving_gt"]) for _, d in integrator.scan_data())

    for tolerance in (0.01, 0.03, 0.05, 0.08):  # 0.08 > half a voxel: the k-d tree itself
        tree = score_map(static_points(streamed), truth(), tolerance)
        assert score_streamed(streamed, integrator.index, 0.1, truth(), tolerance) == tree
    assert 0 < tree.static_kept < tree.static_points  # two points a voxel lose some
