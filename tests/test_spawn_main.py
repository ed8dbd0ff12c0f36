"""A user's script without a ``__main__`` guard builds with the labeler process (it used to hang:
the worker ran the script's build again while it started)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from mambamos_tiny import write_tiny_sequence

from staticmap.pipeline.spawn_main import main_script_hidden, refers_to_main

REPO = Path(__file__).resolve().parents[1]


def run_script(script: Path, timeout: float, cwd: Path | None = None):
    """``python script`` with this checkout on the path, its output captured."""
    return subprocess.run(
        [sys.executable, str(script)],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


class _Reader:
    pass


def test_arguments_that_name_the_main_script_keep_it(monkeypatch):
    main = sys.modules["__main__"]
    monkeypatch.setattr(_Reader, "__module__", "__main__")
    monkeypatch.setattr(main, "_Reader", _Reader, raising=False)
    assert refers_to_main((_Reader(),))
    assert not refers_to_main(({"path": "seq"}, 3))
    monkeypatch.setattr(main, "__file__", "/somewhere/script.py", raising=False)
    with main_script_hidden((_Reader(),)):
        assert main.__file__ == "/somewhere/script.py"  # the child needs the script
    with main_script_hidden(({"path": "seq"},)):
        assert main.__file__ is None  # the child skips it
    assert main.__file__ == "/somewhere/script.py"


@pytest.mark.slow
def test_a_script_without_a_main_guard_builds_with_the_labeler_process(tmp_path):
    import torch

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    torch.manual_seed(0)
    save_checkpoint(MambaMOS(preset("cpu", num_scans=3)).eval(), tmp_path / "w.pt")
    sequence = write_tiny_sequence(tmp_path / "seq", frames=5)
    script = tmp_path / "build_it.py"
    script.write_text(
        textwrap.dedent(
            f"""
            from staticmap.datasets import open_sequence
            from staticmap.pipeline.build import build_static_map
            from staticmap.pipeline.config import BuildConfig

            config = BuildConfig.model_validate({{
                "labeler": {{"weights": {str(tmp_path / "w.pt")!r}, "window": 3}},
                "poses": {{"source": "ground-truth"}},
                "output": {{"picture": False}},
                "pipeline": {{"labeler_process": True}},
            }})
            report = build_static_map(
                open_sequence({str(sequence)!r}), config, {str(tmp_path / "out")!r},
                progress=False,
            )
            print("labeler process:", report["labeler_process"])
            """
        )
    )
    done = run_script(script, timeout=240, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "labeler process: True" in done.stdout
    assert (tmp_path / "out" / "static_map.ply").exists()


def test_a_reader_defined_in_a_script_is_seen_from_its_pool_workers_too(tmp_path):
    """A script's pool worker (itself spawned) names the script ``__mp_main__``: a reader class
    defined there still needs the script in the labeler process (compare_removal.py's case)."""
    script = tmp_path / "pool.py"
    script.write_text(
        textwrap.dedent(
            """
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            class Reader:
                pass

            def check():
                from staticmap.pipeline.spawn_main import refers_to_main
                return refers_to_main((Reader(),))

            if __name__ == "__main__":
                context = multiprocessing.get_context("spawn")
                with ProcessPoolExecutor(1, mp_context=context) as pool:
                    print("refers:", pool.submit(check).result())
            """
        )
    )
    done = run_script(script, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "refers: True" in done.stdout
