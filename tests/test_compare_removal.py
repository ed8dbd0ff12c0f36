"""benchmarks/compare_removal.py on a tiny drive: each method's row is sane, the table and the
picture are written, and a method run in a spawned process scores like one run in-process."""

import compare_removal as cr
import pytest
from _sequences import drive, ensure_sequence

SCORES = ("SA", "DA", "AA", "HA")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    # Dense traffic so a few hundred ground-truth dynamic points exist even in 8 frames.
    config = drive(8, seed=5, beams=16, columns=256, moving_cars=20, pedestrians=20)
    return ensure_sequence(tmp_path_factory.mktemp("compare") / "tiny", config)


def check_row(row, method):
    assert row["method"] == method and row["frames"] == 8
    assert row["dynamic_points"] > 0 and row["static_points"] > 0
    for key in SCORES:
        assert 0.0 <= row[key] <= 100.0, (key, row[key])
    assert 0 <= row["ghosts_after"] <= row["ghosts_before"] == row["dynamic_points"]
    assert 0 <= row["static_lost"] <= row["static_points"]
    assert row["seconds_per_scan"] >= 0.0 and row["peak_memory_mb"] > 0.0


def test_raw_keeps_everything(folder):
    row = cr.evaluate("raw", folder)
    check_row(row, "raw")
    assert row["SA"] == 100.0 and row["DA"] == 0.0 and row["static_lost"] == 0
    assert row["ghosts_after"] == row["ghosts_before"]
    assert row["output_points"] == row["static_points"] + row["dynamic_points"]
    assert row["mos_seconds_per_scan"] is None


def test_dufomap_row(folder):
    pytest.importorskip("dufomap")
    check_row(cr.evaluate("dufomap", folder), "dufomap")


@pytest.mark.parametrize("method", ["dor-fusion", "dor-range-scan-ratio"])
def test_dynamic_object_removal_rows(folder, method):
    pytest.importorskip("dynamic_object_removal")
    check_row(cr.evaluate(method, folder), method)


def test_staticmap_free_space_row(folder):
    row = cr.evaluate("staticmap-free-space", folder)
    check_row(row, "staticmap-free-space")
    assert row["mos_seconds_per_scan"] is None


def test_isolated_run_scores_the_same(folder):
    here = cr.evaluate("raw", folder)
    there = cr.isolated(cr.evaluate, "raw", str(folder))
    for key in (*SCORES, "output_points", "ghosts_after", "static_lost"):
        assert there[key] == here[key]


def test_table_and_picture(folder, tmp_path):
    rows = [{"sequence": "tiny", **cr.evaluate(m, folder)} for m in ("raw", "staticmap-free-space")]
    text = cr.table(rows)
    assert text.count("\n") == 3 and "raw accumulation" in text and "| - |" in text
    picture = tmp_path / "aa.png"
    cr.plot(rows, picture)
    assert picture.stat().st_size > 1000


def test_mambamos_rows_skip_without_weights(tmp_path):
    assert "does not exist" in cr.mambamos_available(str(tmp_path / "missing.pt"))


def test_staticmap_scored_like_its_own_report(folder, tmp_path):
    """Hiding the labels from the build changes nothing but who scores the map."""
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    _, labeler, integrator = cr.STATICMAP["staticmap-free-space"]
    config = BuildConfig.model_validate(
        {
            "labeler": {"name": labeler},
            "poses": {"source": "ground-truth"},
            "integrator": integrator,
            "output": {"picture": False, "labels": False},
        }
    )
    report = build_static_map(cr.load(folder)[0], config, tmp_path / "map", progress=False)
    row = cr.evaluate("staticmap-free-space", folder)
    assert row["ghosts_after"] == report["ghosts_after"]
    for key in SCORES:
        assert row[key] == pytest.approx(report[key], abs=1e-3)


@pytest.mark.slow
def test_mambamos_rows_run_with_given_weights(folder, tmp_path):
    """The MOS rows' code path, with a tiny untrained network standing in for the weights."""
    import torch
    from mambamos_tiny import TINY_MODEL

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    torch.manual_seed(0)
    weights = tmp_path / "tiny.pt"
    save_checkpoint(MambaMOS(preset("cpu", **TINY_MODEL)).eval(), weights)
    assert cr.mambamos_available(str(weights)) is None
    for method in ("staticmap-mambamos", "staticmap-both"):
        row = cr.evaluate(method, folder, str(weights))
        check_row(row, method)
        assert row["mos_seconds_per_scan"] > 0.0
