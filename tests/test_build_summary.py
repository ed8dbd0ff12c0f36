"""What a build prints at its end (issue 30): the result in a few lines, each count named."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

from staticmap.cli.build import default_out
from staticmap.pipeline.summary import build_summary

ROOT = Path(__file__).resolve().parents[1]

LABELLED = {
    "frames": 60,
    "raw_points": 1_666_798,
    "static_points": 1_576_090,
    "removed_points": 90_708,
    "removed_by_both": 75_350,
    "removed_by_mos_only": 6_613,
    "removed_by_free_space_only": 8_745,
    "input_points": 3_747_557,
    "labelled_frames": 60,
    "SA": 99.58,
    "DA": 98.905,
    "AA": 99.242,
    "held_out_scans": 6,
    "held_out_ghosts_before": 68_387,
    "held_out_ghosts_after": 1,
    "ground_truth": {"dynamic_points": 122_520, "ghosts_after": 1_342},
}


def test_the_summary_names_map_points_and_input_points_apart():
    lines = build_summary(LABELLED, Path("out/map"))
    text = "\n".join(lines)
    assert len(lines) <= 8
    assert "1,576,090 of the raw map's 1,666,798 points kept, 90,708 removed (5.4 %)" in text
    assert "3,747,557 points thinned in the voxel map (44.5 % of them)" in text
    assert "the input scans' moving points, by the labels of 60 scans): 122,520" in text
    assert "staticmap view out/map" in text and "time" not in text


def test_the_poses_fit_is_said_and_bad_scans_named():
    quality = {"rmse_median": 0.017, "rmse_max": 0.022, "poor_fit_scans": [], "weak_scans": []}
    report = dict(LABELLED, registration={"checked_poses": "odometry", "quality": quality})
    text = "\n".join(build_summary(report, Path("m")))
    assert "poses (odometry): each scan 1.7 cm rmse off the surfaces" in text
    assert "fit poorly" not in text
    bad = dict(quality, poor_fit_scans=[3], weak_scans=[10, 13])
    report["registration"] = {"checked_poses": "given", "quality": bad, "unconverged_scans": [4]}
    text = "\n".join(build_summary(report, Path("m")))
    assert (
        "poses (given)" in text and "fit poorly: scans 3; weakly constrained: scans 10, 13" in text
    )
    assert "ICP did not converge: 1 scans" in text
    refined = {"residual_before_cm": 0.569, "residual_after_cm": 0.406, "poor_scans": [7]}
    report["registration"] = {"smoothed_quality": quality, "refinement": refined}
    text = "\n".join(build_summary(report, Path("m")))
    assert "residual 0.569 -> 0.406 cm (median)" in text
    assert "fit poorly after refining: scans 7" in text


def test_without_labels_the_held_out_check_is_not_called_a_ghost_count():
    report = {k: v for k, v in LABELLED.items() if k not in ("ground_truth", "SA", "DA", "AA")}
    text = "\n".join(build_summary(report, Path("m")))
    assert "6 held-out scans" in text and "68,387 raw map points and 1 of the kept" in text
    assert "lower bound on the ghosts left, not a count" in text and "ghost points" not in text
    report.update(held_out_ghosts_before=None, held_out_ghosts_after=None)
    assert "no ghost estimate" in "\n".join(build_summary(report, Path("m")))


def test_the_default_output_is_beside_the_input_named_after_it(tmp_path):
    folder = tmp_path / "drive_0002"
    folder.mkdir()
    bag = tmp_path / "drive.bag"
    bag.write_bytes(b"")
    assert default_out(folder) == tmp_path / "drive_0002_staticmap"
    assert default_out(bag) == tmp_path / "drive_staticmap"
    assert default_out(Path(str(folder) + "/")) == tmp_path / "drive_0002_staticmap"


def test_detail_loggers_are_quiet_unless_verbose():
    from staticmap.logs import setup_logging, verbose

    try:
        setup_logging(logging.INFO)
        assert not logging.getLogger("staticmap.integrator.map").isEnabledFor(logging.INFO)
        assert logging.getLogger("staticmap.poses.pipeline").isEnabledFor(logging.INFO)
        assert not verbose()
        setup_logging(logging.DEBUG)
        assert logging.getLogger("staticmap.integrator.map").isEnabledFor(logging.INFO)
        assert verbose()
    finally:
        setup_logging(logging.INFO)


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "from staticmap.cli import main; main()", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )


def test_a_text_file_named_bin_is_one_line_naming_it(tmp_path):
    scans = tmp_path / "seq" / "velodyne"
    scans.mkdir(parents=True)
    for k in range(2):
        (scans / f"{k:06d}.bin").write_bytes(b"hello this is a text file, 32 b\n")
    done = cli("build", str(tmp_path / "seq"), "--out", str(tmp_path / "o"), "--labeler", "none")
    assert done.returncode == 2
    error = done.stderr.strip().splitlines()[-1]
    assert error.startswith(f"error: {scans / '000000.bin'}: frame 0: not a LiDAR scan")
    assert "overflow" not in done.stderr and "voxel_size" not in done.stderr


def test_wrong_labeler_and_cuda_on_a_cpu_torch_are_one_line_before_any_work(tmp_path):
    from importlib import metadata

    (tmp_path / "seq").mkdir()
    for args, expected in (
        (["--labeler", "foo"], "labeler.name: Input should be"),
        (["--device", "cud"], "expected cpu, cuda, cuda:N or auto"),
    ):
        done = cli("build", str(tmp_path / "seq"), "--out", str(tmp_path / "o"), *args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert expected in done.stderr and "http" not in done.stderr
    if "+cpu" in metadata.version("torch"):
        done = cli("build", str(tmp_path / "seq"), "--out", str(tmp_path / "o"), "--device", "cuda")
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        assert "STATICMAP_TORCH" in done.stderr and "odometry" not in done.stderr
