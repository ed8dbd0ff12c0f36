"""The free-space pass split between two casters gives the one-caster tallies and result."""

import multiprocessing

import numpy as np
from test_integrator import wall_scene

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.casting import FreeSpaceCaster, SharedClaims


class _Helper:
    """A stand-in for the labeler process: a second caster in this process, with the same
    shared claims, which casts every other chunk before the build's caster gets them."""

    def __init__(self):
        self.counter = multiprocessing.get_context("spawn").Value("i", 0)
        self.cast_scans = 0

    def cast(self, setup, files, held_out, chunks):
        self.caster = FreeSpaceCaster.from_setup(setup)
        self.files, self.held_out = files, held_out
        return _Alternating(SharedClaims(self.counter), self)

    def take_one(self):
        one = _Once(SharedClaims(self.counter))
        self.cast_scans += self.caster.cast(self.files, self.held_out, one)

    def scans_cast(self):
        return self.cast_scans

    def cast_result(self, on_wait=None):
        while cast := self.caster.cast(self.files, self.held_out, SharedClaims(self.counter)):
            self.cast_scans += cast
        return {**self.caster.tallies(), "scans": np.array(self.cast_scans)}


class _Once:
    def __init__(self, claims):
        self.claims, self.used = claims, False

    def claim(self, total):
        if self.used:
            return None
        self.used = True
        return self.claims.claim(total)


class _Alternating:
    """The build's claims: before each of its chunks, the helper takes one."""

    def __init__(self, claims, helper):
        self.claims, self.helper = claims, helper

    def claim(self, total):
        self.helper.take_one()
        return self.claims.claim(total)


def _integrated(tmp_path, helper=None, config=None):
    config = config or IntegratorConfig(holdout_every=3)
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, (origin, points, moving) in enumerate(wall_scene(frames=9)):
        integrator.add_scan(
            k,
            points,
            origin,
            np.full(len(points), -5.0, np.float32),
            moving_gt=moving,
            timestamp=0.1 * k,
        )
    integrator.integrate_free_space(helper=helper)
    return integrator


def test_two_casters_sharing_the_chunks_give_the_one_caster_result(tmp_path):
    alone = _integrated(tmp_path / "a")
    helper = _Helper()
    shared = _integrated(tmp_path / "b", helper)
    assert 0 < helper.cast_scans < 9  # both casters did part of the work
    np.testing.assert_array_equal(alone.void, shared.void)
    np.testing.assert_array_equal(alone.held_out_void, shared.held_out_void)
    np.testing.assert_array_equal(alone.guard.free_scans, shared.guard.free_scans)
    np.testing.assert_array_equal(alone.guarded, shared.guarded)
    assert alone.void.any() and alone.held_out_count == shared.held_out_count == 3


def test_the_second_caster_reads_the_group_table_the_first_built(tmp_path, monkeypatch):
    from staticmap.integrator.freespace import FreeSpace

    loaded, with_table = [], FreeSpace.with_table
    monkeypatch.setattr(
        FreeSpace,
        "with_table",
        classmethod(lambda cls, *args: loaded.append(args[0]) or with_table(*args)),
    )
    alone = _integrated(tmp_path / "a")
    assert not loaded  # one process: no table is written
    shared = _integrated(tmp_path / "b", _Helper())
    assert len(loaded) == 1  # one group, built by one caster, read by the other
    np.testing.assert_array_equal(alone.void, shared.void)
    np.testing.assert_array_equal(alone.held_out_void, shared.held_out_void)
    np.testing.assert_array_equal(alone.guard.free_scans, shared.guard.free_scans)
    assert not list((tmp_path / "b").rglob("*table*"))  # removed by ``finish``
