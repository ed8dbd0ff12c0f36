"""The kernels' two ways to run: numba's JIT and the extension compiled ahead of time."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mambamos.kernels import extension, mode
from mambamos.kernels.types import any_layout_key, call_key, numba_key, value_key

ROOT = Path(__file__).resolve().parents[1]
KITTI360 = ROOT.parent / "shared" / "data" / "kitti360_drive"

VALUES = [
    np.zeros(3, np.float32),
    np.zeros((2, 3), np.int64),
    np.zeros((2, 3), np.float32).T,
    np.zeros((4, 3))[::2],
    np.zeros(5)[::2],
    np.zeros((1, 3), np.float32),
    np.zeros(4, bool),
    np.zeros(2, np.uint8),
    np.zeros((1, 2, 3, 4), np.int32),
    np.float32(0.5),
    np.int64(3),
    np.uint64(7),
    3,
    0.25,
    True,
    np.bool_(False),
]


def test_argument_keys_match_numba_types():
    """A call's key (no numba import) is the key of the type numba gives each value, so a
    call finds the version the JIT compiled for it."""
    import numba

    for value in VALUES:
        assert value_key(value) == numba_key(numba.typeof(value)), value
    assert call_key((np.zeros(3), None)) == ("f8[1C]", None)  # nothing compiled takes None
    assert any_layout_key(("f4[2F]", "i8", "u1[1C]")) == ("f4[2A]", "i8", "u1[1A]")


def test_a_changed_kernel_source_makes_the_extension_stale(tmp_path, monkeypatch):
    """A record whose source hash, Python or CPU differs from this process's is never used."""
    import staticmap  # noqa: F401  (the package whose folder the hashes are taken under)

    modules = ["staticmap.integrator.rays"]
    record = {
        "module": "missing_module",
        "file": "missing.so",
        "exports": {},
        "machine": extension.machine(),
        "sources": extension.source_hashes(modules),
    }
    monkeypatch.setattr(extension, "folders", lambda package: [tmp_path])
    for change in (
        {"sources": {modules[0]: "0" * 64}},
        {"machine": {**record["machine"], "cpu": "another"}},
    ):
        (tmp_path / extension.RECORD).write_text(json.dumps({**record, **change}))
        assert extension._stale("staticmap", {**record, **change})
        assert extension.find_extension("staticmap") is None
    assert extension._stale("staticmap", record) is None  # fresh, but the .so is missing:
    (tmp_path / extension.RECORD).write_text(json.dumps(record))
    assert extension.find_extension("staticmap") is None  # not loadable, so not used


PROBE = """
import sys, json
import numpy as np
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.rays import TRACKED, mark_free_space
from mambamos.ops.voxelize import cell_bounds, sample_voxels
from mambamos.kernels import mode
rng = np.random.default_rng(0)
keys = np.unique(rng.integers(0, 1 << 40, 20000))
blocks = BlockSet(keys)
state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
points = rng.normal(0, 20, (5000, 3))
seen = mark_free_space(np.zeros(3), points, IntegratorConfig(), blocks, state)
coord = rng.random((3000, 3), dtype=np.float32) * 10
batch = np.zeros(3000, np.int64)
mins = cell_bounds(coord, np.float32(0.25), batch, 1)
out = [int(seen.sum()), int(blocks.table.sum()), np.asarray(mins).tolist()]
print(json.dumps({"out": out, "numba": "numba" in sys.modules,
                  "modes": [mode("staticmap"), mode("mambamos")]}))
"""


def _probe(jit: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("STATICMAP_KERNELS", None)
    if jit:
        env["STATICMAP_KERNELS"] = "jit"
    done = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, cwd=ROOT, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def _compiled() -> bool:
    return mode("staticmap") == "aot" and mode("mambamos") == "aot"


@pytest.mark.skipif(
    not _compiled(), reason="no fresh compiled kernels here (staticmap compile-kernels)"
)
def test_compiled_kernels_skip_numba_and_equal_the_jit():
    compiled, jit = _probe(jit=False), _probe(jit=True)
    assert compiled["modes"] == ["aot", "aot"] and not compiled["numba"]
    assert jit["modes"] == ["jit", "jit"] and jit["numba"]
    assert compiled["out"] == jit["out"]


FALLBACK = """
import sys, numpy as np
from mambamos.ops.voxelize import cell_bounds
from mambamos.kernels import mode
coord = np.random.default_rng(0).random((100, 3))  # float64: not a type a build passes
before = mode("mambamos")
low = cell_bounds(coord, 0.25, np.zeros(100, np.int64), 1)
print(before, mode("mambamos"), "numba" in sys.modules, np.asarray(low).tolist())
"""


@pytest.mark.skipif(
    not _compiled(), reason="no fresh compiled kernels here (staticmap compile-kernels)"
)
def test_a_call_with_types_not_compiled_switches_to_the_jit():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("STATICMAP_KERNELS", None)
    words = subprocess.run(
        [sys.executable, "-c", FALLBACK],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=True,
    ).stdout.split(maxsplit=3)
    assert words[:3] == ["aot", "jit", "True"]


KERNEL_MODULE = """
import numpy as np
from mambamos.kernels import intrinsic, kernel

@intrinsic
def fma(typingctx, a, b, c):
    from numba import types

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float32(types.float32, types.float32, types.float32), codegen

@kernel
def _half(x):
    return fma(x, np.float32(0.5), np.float32(0.0))

@kernel
def halves(values, out):
    for i in range(len(values)):
        out[i] = _half(values[i])
    return out.sum()
"""

RUN = """
import sys, numpy as np
from mambamos.kernels import mode
from kdemo.loops import halves
values = np.arange(5, dtype=np.float32)
out_type = np.float64 if "float64" in sys.argv else np.float32  # float64: not compiled
total = halves(values, np.empty(5, out_type))
if "compile" in sys.argv:
    from mambamos.kernels.compile import compile_package
    compile_package("kdemo")
print(mode("kdemo"), "numba" in sys.modules, float(total))
"""


@pytest.mark.slow
def test_compile_a_package_ahead_of_time(tmp_path):
    """The versions that ran with the JIT become the extension; a new process uses it without
    numba, with the same result; a call with other types switches to the JIT (an intrinsic
    included); an edit of the kernel's module makes the extension stale."""
    package = tmp_path / "kdemo"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "loops.py").write_text(KERNEL_MODULE)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    env.pop("STATICMAP_KERNELS", None)

    def run(*args, jit=False):
        extra = {"STATICMAP_KERNELS": "jit"} if jit else {}
        return subprocess.run(
            [sys.executable, "-c", RUN, *args],
            capture_output=True,
            text=True,
            env={**env, **extra},
            cwd=tmp_path,
            check=True,
        ).stdout.split()

    assert run("compile", jit=True) == ["jit", "True", "5.0"]
    assert (package / "_compiled" / extension.RECORD).is_file()
    assert run() == ["aot", "False", "5.0"]
    assert run("float64") == ["jit", "True", "5.0"]  # the kernels and the intrinsic by numba
    (package / "loops.py").write_text(KERNEL_MODULE + "\n# edited\n")
    assert run() == ["jit", "True", "5.0"]


@pytest.mark.skipif(
    not _compiled(), reason="no fresh compiled kernels here (staticmap compile-kernels)"
)
def test_keyword_arguments_reach_the_compiled_function():
    from mambamos.ops.voxelize import cell_bounds

    coord = np.random.default_rng(0).random((50, 3), dtype=np.float32)
    batch = np.zeros(50, np.int64)
    assert np.array_equal(
        cell_bounds(coord, np.float32(0.25), batch, 1),
        cell_bounds(coord, np.float32(0.25), batch=batch, samples=1),
    )


def test_without_a_c_compiler_compiling_says_so(tmp_path):
    """No C compiler: one MambaMOSError that says what is missing, no extension written."""
    package = tmp_path / "kdemo"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "loops.py").write_text(KERNEL_MODULE)
    script = RUN.replace(
        'compile_package("kdemo")',
        """try:
        compile_package("kdemo")
    except Exception as error:
        print(type(error).__name__, "C compiler" in str(error))""",
    )
    env = {
        **os.environ,
        "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}",
        "STATICMAP_KERNELS": "jit",
        "CC": str(tmp_path / "no-such-cc"),
    }
    words = subprocess.run(
        [sys.executable, "-c", script, "compile"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=True,
    ).stdout.split()
    assert words[:2] == ["MambaMOSError", "True"]
    assert not (package / "_compiled" / extension.RECORD).exists()
