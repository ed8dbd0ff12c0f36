"""The label-free report: removed points by evidence, points the guard kept against MOS, and
the ghost estimate from held-out scans, whose rays the removal never used."""

import json

import numpy as np
from typer.testing import CliRunner

from staticmap.compare import compare_maps, held_out_positions
from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.map import MapResult
from staticmap.integrator.result import removal_evidence
from staticmap.pipeline.report import format_table, make_report


def result_with(mos, guarded, void, held_out_void=None):
    n = len(mos)
    moving = (mos & ~guarded) | void
    return MapResult(
        points=np.zeros((n, 3), np.float32),
        intensity=np.zeros(n, np.float32),
        moving=moving,
        moving_gt=np.zeros(n, bool),
        void=void,
        voxels=n,
        mos=mos,
        guarded=guarded,
        held_out_void=held_out_void,
        held_out_scans=0 if held_out_void is None else 2,
    )


def flags(text):
    return np.array([c == "1" for c in text])


def test_removed_points_are_split_by_the_evidence_that_removed_them():
    mos = flags("11110000")
    guarded = flags("10101000")
    void = flags("01100100")
    result = result_with(mos, guarded, void)
    evidence = removal_evidence(result)
    # point 0: MOS, guarded, kept; 1: MOS + void; 2: MOS guarded but seen through: free space;
    # 3: MOS only; 4: guarded, no MOS: kept; 5: void only; 6, 7: kept.
    assert evidence == {
        "removed_by_mos_only": 1,
        "removed_by_free_space_only": 2,
        "removed_by_both": 1,
        "guard_kept_against_mos": 1,
    }
    assert sum(v for k, v in evidence.items() if k.startswith("removed")) == result.moving.sum()


def test_without_labels_the_ghosts_are_the_held_out_estimate():
    held_out = flags("11000110")
    result = result_with(flags("10000000"), flags("00000000"), flags("00000100"), held_out)
    report = make_report(result, 2, None, {})
    # raw: 4 points seen through by held-out rays; kept: 1 and 6 (0 and 5 were removed)
    assert report["held_out_ghosts_before"] == report["ghosts_before"] == 4
    assert report["held_out_ghosts_after"] == report["ghosts_after"] == 2
    assert report["ghost_source"].startswith("held-out scans")
    text = format_table({"clean": report})
    assert "kept by the guard against MOS" in text and "held-out rays see through, kept" in text
    nothing_held_out = make_report(result_with(flags("10"), flags("00"), flags("00")), 2, None, {})
    assert nothing_held_out["ghosts_after"] is None
    assert nothing_held_out["ghost_source"].startswith("none")


def ghost_scene():
    """Scan 0 sees a box at x = 5 in front of a wall at x = 10; scan 1, from the same place,
    sees the wall through where the box stood."""
    rng = np.random.default_rng(0)
    wall = np.c_[np.full(20000, 10.0), rng.uniform(-3, 3, 20000), rng.uniform(0, 3, 20000)]
    box = rng.uniform([4.6, -0.4, 1.0], [5.4, 0.4, 1.8], (2000, 3))
    origin = np.array([0.0, 0.0, 1.4])
    return origin, [np.concatenate([wall, box]).astype(np.float32), wall.astype(np.float32)]


def integrate(tmp_path, holdout_every):
    origin, scans = ghost_scene()
    # No cap: the raw map is every point, so the box is points 20000 to 22000 of it.
    config = IntegratorConfig(
        holdout_every=holdout_every, use_mos=False, max_points_per_voxel=0, cap_cells=0
    )
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, points in enumerate(scans):
        integrator.add_scan(k, points, origin, np.full(len(points), -5.0, np.float32))
    integrator.integrate_free_space()
    return integrator.result()


def test_a_held_out_scan_only_counts_what_it_sees_through(tmp_path):
    removed = integrate(tmp_path / "all", holdout_every=0)  # scan 1's rays remove the box
    box = np.zeros(len(removed.points), bool)
    box[20000:22000] = True
    assert removed.moving[box].mean() > 0.5 and removed.held_out_void is None
    held = integrate(tmp_path / "held", holdout_every=2)  # scan 1 is held out: it only counts
    assert not held.moving.any() and held.held_out_scans == 1
    report = make_report(held, 2, None, {})
    assert report["held_out_ghosts_after"] == (held.held_out_void & held.static).sum()
    assert report["held_out_ghosts_after"] >= 0.5 * box.sum()
    assert held.held_out_void[box].sum() == held.held_out_void.sum()  # never the wall


def test_compare_counts_only_the_held_out_scans():
    from staticmap.scan import Scan

    origin, scans = ghost_scene()
    pose = np.eye(4)
    pose[:3, 3] = origin

    class Unlabelled:
        has_labels = False

        def __len__(self):
            return 2

        def __getitem__(self, k):
            return Scan(points=scans[k] - origin, index=k, pose=pose)

    poses = np.stack([pose, pose])
    raw = np.concatenate(scans)
    assert held_out_positions(2, 2) == [1] and held_out_positions(25, 10) == [9, 19]
    held = compare_maps({"raw": raw}, Unlabelled(), poses, held_out_every=2)["raw"]
    assert held["ghosts"] >= 1000 and held["ghost_source"].startswith("held-out")
    only_scan_0 = compare_maps({"raw": raw}, Unlabelled(), poses, held_out_every=1)
    assert only_scan_0["raw"]["ghosts"] >= held["ghosts"]  # every scan held out: both count


def test_cli_compare_prints_the_build_figures(tmp_path):
    from staticmap.cli import app
    from staticmap.io.kitti import write_kitti_poses
    from staticmap.io.ply import write_ply

    origin, scans = ghost_scene()
    sequence = tmp_path / "seq"
    sequence.mkdir()
    for k, points in enumerate(scans):
        np.save(sequence / f"{k:06d}.npy", points - origin)
    pose = np.eye(4)
    pose[:3, 3] = origin
    write_kitti_poses(sequence / "poses.txt", np.stack([pose, pose]))
    out = tmp_path / "map"
    out.mkdir()
    raw = np.concatenate(scans)
    for name, points in (("raw_map", raw), ("static_map", scans[1])):
        write_ply(out / f"{name}.ply", {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]})
    built = {
        "frame_range": [0, 2],
        "held_out_every": 2,
        "free_space_pose_error": 1,
        "removed_by_mos_only": 7,
        "removed_by_free_space_only": 0,
        "removed_by_both": 0,
        "guard_kept_against_mos": 5,
    }
    (out / "report.json").write_text(json.dumps(built))
    result = CliRunner().invoke(
        app,
        ["compare", str(out / "raw_map.ply"), str(out / "static_map.ply"), "--gt", str(sequence)],
    )
    assert result.exit_code == 0, result.output
    rows = {line.split("  ")[0]: line.split() for line in result.output.splitlines()}
    assert rows["kept by the guard against MOS"][-1] == "5"
    assert rows["removed by MOS only"][-1] == "7"
    after = rows["ghost points after"]
    assert after[-1] == "0" and int(after[-2].replace(",", "")) >= 1000
    assert "held-out scans' rays" in result.output


def test_maps_are_scored_on_the_points_the_raw_map_holds():
    """A labelled point the raw map's thinning left out counts for neither map: the raw map
    scores SA 100 and DA 0 exactly, the clean map on the same points (issue 30, item 12)."""
    from staticmap.metrics import score_maps

    static = np.c_[np.arange(10.0), np.zeros(10), np.zeros(10)]
    moving = np.c_[np.arange(4.0), np.full(4, 5.0), np.zeros(4)]
    truth = [(np.r_[static, moving], np.r_[np.zeros(10, bool), np.ones(4, bool)])]
    raw = np.r_[static[:9], moving[:3]]  # thinned: one static and one moving point gone
    clean = np.r_[static[:8], moving[2:3]]  # one more static point and two moving ones removed
    plain = score_maps({"raw": raw, "clean": clean}, truth)
    assert plain["raw"].DA == 25.0  # the thinned moving point counts as removed
    scores = score_maps({"raw": raw, "clean": clean}, truth, reference="raw")
    assert (scores["raw"].SA, scores["raw"].DA, scores["raw"].AA) == (100.0, 0.0, 0.0)
    assert scores["clean"].static_points == 9 and scores["clean"].dynamic_points == 3
    assert scores["clean"].static_kept == 8 and scores["clean"].dynamic_removed == 2
