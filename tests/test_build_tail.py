"""The build's tail in fewer passes over the store gives what the former passes gave: the map's
chunks (one gather per flag), the maps and labels from one pass, the picture's panels and the
counts from one pass."""

import numpy as np

from staticmap.integrator.result import MapResult, counted_chunks, map_counts
from staticmap.pipeline.outputs import write_maps
from staticmap.pipeline.report import report_panels
from tests.test_free_space_tiles import _driven

FIELDS = (
    "points",
    "intensity",
    "moving",
    "moving_gt",
    "void",
    "mos",
    "guarded",
    "held_out_void",
    "voxel",
)


def decided(tmp_path):
    """A map with every kind of evidence: MOS, the guard, free space, held-out scans."""
    return _driven(tmp_path / "work", budget=10**9)


def former_chunks(integrator):
    """The map's chunks as ``_map_chunks`` made them before (each flag gathered per use)."""
    for _index, data in integrator.scan_data():
        kept = data["kept"]
        voxel, log_odds = data["voxel"][kept], data["log_odds"][kept]
        yield MapResult(
            points=data["points"][kept],
            intensity=data["intensity"],
            moving=integrator.moving_points(log_odds, voxel),
            moving_gt=data["moving_gt"][kept],
            void=integrator._void(voxel),
            voxels=len(integrator.index),
            mos=log_odds > integrator.mos_threshold,
            guarded=integrator._guarded(voxel),
            held_out_void=integrator.flags.of("held_out_void", voxel),
            held_out_scans=integrator.held_out_count,
            voxel=voxel,
        )


def same(a: MapResult, b: MapResult) -> bool:
    return all(
        getattr(a, f).dtype == getattr(b, f).dtype and np.array_equal(getattr(a, f), getattr(b, f))
        for f in FIELDS
    )


def test_chunks_and_labelled_chunks_equal_the_former_chunks_and_labels(tmp_path):
    integrator = decided(tmp_path)
    streamed = integrator.streamed()
    former = list(former_chunks(integrator))
    assert any(c.moving.any() for c in former) and any(c.held_out_void.any() for c in former)
    assert any((c.mos & c.guarded).any() for c in former)  # the guard kept some against MOS
    assert all(same(a, b) for a, b in zip(streamed.chunks(), former, strict=True))
    labels = list(integrator.scan_labels())
    for (index, chunk, moving), (label_index, expected), old in zip(
        integrator.labelled_chunks(), labels, former, strict=True
    ):
        assert index == label_index and moving.dtype == bool
        assert np.array_equal(moving, expected) and same(chunk, old)


def test_maps_written_from_the_labelled_chunks_are_the_same_bytes(tmp_path):
    integrator = decided(tmp_path)
    for name, chunks in (
        ("alone", None),
        ("labelled", (c for _, c, _ in integrator.labelled_chunks())),
    ):
        (tmp_path / name).mkdir()
        write_maps(tmp_path / name, integrator.streamed(), ["run_id x"], chunks)
    for name in ("raw_map.ply", "static_map.ply"):
        assert (tmp_path / "alone" / name).read_bytes() == (
            tmp_path / "labelled" / name
        ).read_bytes()


def test_one_pass_counts_and_samples_as_two_passes_did(tmp_path):
    integrator = decided(tmp_path)
    trajectory = np.tile(np.eye(4), (len(integrator.scans), 1, 1))
    counted = integrator.streamed()
    assert counted.raw_points == integrator.stored_points
    for _chunk in counted_chunks(counted):
        pass
    assert counted.counts == map_counts(integrator.streamed())
    whole = integrator.result()  # in memory: the former form (counts, then sampling)
    for max_points in (100, 10**9):
        streamed = integrator.streamed()
        panels, expected = (
            report_panels(streamed, trajectory, max_points),
            report_panels(whole, trajectory, max_points),
        )
        assert streamed.counts == map_counts(whole)
        for got, want in zip(panels, expected, strict=True):
            assert got["title"] == want["title"] and got.get("moving_name") == want.get(
                "moving_name"
            )
            assert np.array_equal(got["points"], want["points"])
            assert (got["moving"] is None) == (want["moving"] is None)
            if got["moving"] is not None:
                assert np.array_equal(got["moving"], want["moving"])
