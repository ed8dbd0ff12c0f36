"""The labeler process joins the free-space pass only while enough chunks are left (issue 12)."""

import multiprocessing

import numpy as np
import pytest

from staticmap.pipeline import worker_tasks


def test_the_worker_skips_the_pass_when_too_few_chunks_are_left(tmp_path):
    chunks = 9
    counter = multiprocessing.get_context("spawn").Value("i", 0)
    counter.value = chunks - worker_tasks.MIN_SHARED_CHUNKS + 1  # one chunk too few left
    # A missing setup: reading it (joining) would raise.
    done = worker_tasks._cast(tmp_path, counter, str(tmp_path / "no_setup.pkl"), [], [], chunks)
    with np.load(done["path"]) as tallies:
        assert not tallies.files  # no share: the build adds nothing
    assert counter.value == chunks - worker_tasks.MIN_SHARED_CHUNKS + 1  # nothing claimed
    assert done["seconds"]["free space, labeler process"] >= 0


def test_the_worker_joins_while_enough_chunks_are_left(tmp_path):
    counter = multiprocessing.get_context("spawn").Value("i", 0)
    counter.value = 9 - worker_tasks.MIN_SHARED_CHUNKS  # exactly enough left: it joins
    with pytest.raises(FileNotFoundError, match="no_setup.pkl"):  # it went to read the setup
        worker_tasks._cast(tmp_path, counter, str(tmp_path / "no_setup.pkl"), [], [], 9)


def test_the_worker_starts_with_one_blas_thread(monkeypatch):
    """The spawned worker sees the BLAS variables at 1 unless the user set them; the build's
    own environment is as it was."""
    import os

    from staticmap.blas import BLAS_THREADS, one_blas_thread_env

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    with one_blas_thread_env():
        seen = {name: os.environ.get(name) for name in BLAS_THREADS}
    assert seen == {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "3", "MKL_NUM_THREADS": "1"}
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"


def test_the_bar_counts_the_workers_scans_as_it_casts_them(tmp_path):
    """The free-space bar moves with each scan either process casts: the worker's count is
    read at every local update and while the build waits for the worker's share (it used to
    jump by the whole share at the end)."""
    import types

    from staticmap.integrator.casting import HelperBar
    from staticmap.pipeline.worker import BuildWorker

    tallies = tmp_path / "tallies.npz"
    np.savez(tallies, scans=np.array(5))
    count = multiprocessing.get_context("spawn").Value("i", 0)

    def drain(block, timeout_returns=False):  # the worker casts one scan per poll
        count.value += 1
        if count.value == 5:
            worker._cast = str(tallies)

    worker = types.SimpleNamespace(_cast=None, _cast_scans=count, waited=0.0, _drain=drain)
    worker.scans_cast = lambda: BuildWorker.scans_cast(worker)
    updates = []
    bar = HelperBar(types.SimpleNamespace(update=updates.append), worker)
    count.value = 2  # the worker cast two while this process cast one
    bar.update(1)
    assert updates == [1, 2]
    result = BuildWorker.cast_result(worker, bar.poll)
    assert int(result["scans"]) == 5
    assert updates == [1, 2, 1, 1, 1]  # one scan at a time, all of them
