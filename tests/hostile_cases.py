"""The hostile-input cases of issue 25, shared by tests/test_user_data_safety.py and
benchmarks/hostile_inputs.py (which times them and reads their memory).

Each case prepares its own copy of a small simulated sequence in a workspace and returns a
:class:`Probe`: the command line, the paths whose every file must be unchanged afterwards,
and a pattern the one-line error must match. :func:`run_probe` runs it in a fresh process and
records the exit status, the error, the wall time and the peak memory (``wait4``'s rusage).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
# The child reports its own peak (VmHWM of its memory after exec): ``wait4``'s ru_maxrss would
# count the pages of the parent it was forked from, a pytest process of several hundred MB.
_PEAK = (
    "import atexit, os\n"
    "def _peak():\n"
    "    with open('/proc/self/status') as status, open(os.environ['HOSTILE_PEAK'], 'w') as out:\n"
    "        out.write(status.read())\n"
    "atexit.register(_peak)\n"
)
ENTRY = {
    "staticmap": _PEAK + "from staticmap.cli import main; main()",
    "mambamos": _PEAK + "from mambamos.cli import main; main()",
}


@dataclass
class Probe:
    argv: list[str]
    protected: list[Path]
    expect: str  # a substring of the one-line error
    tool: str = "staticmap"


@dataclass
class Outcome:
    returncode: int
    stderr: str
    stdout: str
    seconds: float
    peak_mb: float
    changed: list[str] = field(default_factory=list)


class Workspace:
    """Fresh copies of one simulated sequence, one per case."""

    def __init__(self, root: Path, sequence: Path):
        self.root, self.sequence = root, sequence

    def folder(self, name: str) -> Path:
        path = self.root / name
        path.mkdir(parents=True)
        return path

    def copy(self, name: str) -> Path:
        target = self.root / name / "seq"
        shutil.copytree(self.sequence, target, symlinks=True)
        return target


def checksums(paths: list[Path]) -> dict[str, str]:
    """sha256 of every file under ``paths`` (a missing path is recorded as missing)."""
    sums: dict[str, str] = {}
    for path in paths:
        if not path.exists() and not path.is_symlink():
            sums[str(path)] = "missing"
            continue
        files = [path] if not path.is_dir() else sorted(p for p in path.rglob("*"))
        for item in files:
            if item.is_symlink():
                sums[str(item)] = f"link {os.readlink(item)}"
            elif item.is_file():
                sums[str(item)] = hashlib.sha256(item.read_bytes()).hexdigest()
            elif item.is_dir():
                sums[str(item)] = "folder"
    return sums


def run_probe(probe: Probe, timeout: float = 120) -> Outcome:
    """Run the probe's command in a fresh process; the input checksums before and after.
    The peak memory is the child's own (``wait4``), killed after ``timeout`` seconds."""
    before = checksums(probe.protected)
    peak_file = tempfile.NamedTemporaryFile(prefix="peak-", delete=False)
    peak_file.close()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HOSTILE_PEAK": peak_file.name}
    with tempfile.TemporaryFile("w+") as stdout, tempfile.TemporaryFile("w+") as stderr:
        start = time.monotonic()
        process = subprocess.Popen(
            [sys.executable, "-c", ENTRY[probe.tool], *probe.argv],
            cwd=ROOT,
            env=env,
            stdout=stdout,
            stderr=stderr,
        )
        timer = threading.Timer(timeout, process.kill)
        timer.start()
        try:
            _pid, status, _usage = os.wait4(process.pid, 0)
        finally:
            timer.cancel()
        seconds = time.monotonic() - start
        process.returncode = os.waitstatus_to_exitcode(status)
        stdout.seek(0)
        stderr.seek(0)
        out_text, err_text = stdout.read(), stderr.read()
    after = checksums(probe.protected)
    changed = sorted(
        name for name in set(before) | set(after) if before.get(name) != after.get(name)
    )
    return Outcome(
        process.returncode, err_text, out_text, seconds, _peak_mb(peak_file.name), changed
    )


def _peak_mb(path: str) -> float:
    """VmHWM from the child's /proc status dump (NaN if it died before writing it)."""
    try:
        text = Path(path).read_text()
    finally:
        os.unlink(path)
    for line in text.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _zero_link(path: Path, device: str = "/dev/zero") -> None:
    path.unlink(missing_ok=True)
    path.symlink_to(device)


def _fifo(path: Path) -> None:
    path.unlink(missing_ok=True)
    os.mkfifo(path)


def _out_of(space: Workspace, name: str) -> Path:
    return space.root / name / "out"


# --- the cases: name -> how to prepare it ---------------------------------------------------


def poses_out_is_input(space: Workspace) -> Probe:
    seq = space.copy("poses_out_is_input")
    return Probe(["poses", str(seq), "--out", str(seq), "--overwrite"], [seq], "is the input")


def poses_out_in_scans(space: Workspace) -> Probe:
    seq = space.copy("poses_out_in_scans")
    return Probe(
        ["poses", str(seq), "--out", str(seq / "velodyne"), "--overwrite"],
        [seq],
        "inside the input",
    )


def build_out_in_scans(space: Workspace) -> Probe:
    seq = space.copy("build_out_in_scans")
    return Probe(
        ["build", str(seq), "--out", str(seq / "velodyne"), "--overwrite", "--labeler", "none"],
        [seq],
        "inside the input",
    )


def build_out_in_labels(space: Workspace) -> Probe:
    seq = space.copy("build_out_in_labels")
    return Probe(
        ["build", str(seq), "--out", str(seq / "labels"), "--overwrite"], [seq], "inside the input"
    )


def build_out_holds_input(space: Workspace) -> Probe:
    seq = space.copy("build_out_holds_input")
    return Probe(
        ["build", str(seq), "--out", str(seq.parent), "--overwrite"], [seq], "holds the input"
    )


def simulate_out_holds_config(space: Workspace) -> Probe:
    seq = space.copy("simulate_out_holds_config")  # an earlier simulate run: it has the marker
    return Probe(
        [
            "simulate",
            str(seq),
            "--frames",
            "2",
            "--config",
            str(seq / "simulation.yaml"),
            "--overwrite",
        ],
        [seq],
        "holds the input",
    )


def build_over_foreign_files(space: Workspace) -> Probe:
    seq = space.copy("build_over_foreign_files")
    out = space.folder("build_over_foreign_files/thesis")
    (out / "thesis.tex").write_text("\\chapter{Introduction}\n")
    (out / "photo.jpg").write_bytes(b"\xff\xd8\xff\xe0" + bytes(64))
    return Probe(
        ["build", str(seq), "--out", str(out), "--overwrite", "--labeler", "none"],
        [seq, out],
        "photo.jpg",
    )


def poses_over_foreign_files(space: Workspace) -> Probe:
    seq = space.copy("poses_over_foreign_files")
    out = space.folder("poses_over_foreign_files/notes")
    (out / "notes.txt").write_text("mine\n")
    return Probe(["poses", str(seq), "--out", str(out), "--overwrite"], [seq, out], "notes.txt")


def predict_out_is_input(space: Workspace) -> Probe:
    seq = space.copy("predict_out_is_input")
    return Probe(
        ["predict", str(seq), "--out", str(seq), "--overwrite"],
        [seq],
        "is the input",
        tool="mambamos",
    )


def predict_over_foreign_files(space: Workspace) -> Probe:
    seq = space.copy("predict_over_foreign_files")
    out = space.folder("predict_over_foreign_files/mine")
    (out / "draft.md").write_text("mine\n")
    return Probe(
        ["predict", str(seq), "--out", str(out), "--overwrite"],
        [seq, out],
        "draft.md",
        tool="mambamos",
    )


def predict_under_a_file(space: Workspace) -> Probe:
    seq = space.copy("predict_under_a_file")
    blocker = seq.parent / "a_file"
    blocker.write_text("mine\n")
    return Probe(
        ["predict", str(seq), "--out", str(blocker / "out")],
        [seq, blocker],
        "not writable",
        tool="mambamos",
    )


def train_out_in_data(space: Workspace) -> Probe:
    seq = space.copy("train_out_in_data")
    return Probe(
        ["train", "--data", str(seq), "--out", str(seq / "run"), "--max-steps", "1"],
        [seq],
        "inside the input",
        tool="mambamos",
    )


def train_over_foreign_files(space: Workspace) -> Probe:
    seq = space.copy("train_over_foreign_files")
    out = space.folder("train_over_foreign_files/mine")
    (out / "paper.pdf").write_bytes(b"%PDF-1.5\n")
    return Probe(
        ["train", "--data", str(seq), "--out", str(out), "--max-steps", "1"],
        [seq, out],
        "paper.pdf",
        tool="mambamos",
    )


def _device_file(file: str, device: str = "/dev/zero") -> Callable[[Workspace], Probe]:
    def case(space: Workspace) -> Probe:
        seq = space.copy(f"{file.replace('/', '_')}_{Path(device).name}")
        _zero_link(seq / file, device)
        return Probe(
            ["build", str(seq), "--out", str(_out_of(space, seq.parent.name)), "--labeler", "none"],
            [seq],
            f"{file}: " if "/" not in file else file,
        )

    return case


def _fifo_file(file: str) -> Callable[[Workspace], Probe]:
    def case(space: Workspace) -> Probe:
        seq = space.copy(f"fifo_{file.replace('/', '_')}")
        _fifo(seq / file)
        return Probe(
            ["build", str(seq), "--out", str(_out_of(space, seq.parent.name)), "--labeler", "none"],
            [seq],
            "not a regular file (a FIFO",
        )

    return case


def fifo_config(space: Workspace) -> Probe:
    seq = space.copy("fifo_config")
    config = seq.parent / "config.yaml"
    _fifo(config)
    return Probe(
        ["build", str(seq), "--out", str(_out_of(space, "fifo_config")), "-c", str(config)],
        [seq],
        "config.yaml: not a regular file (a FIFO",
    )


def _config_case(name: str, text: str, expect: str) -> Callable[[Workspace], Probe]:
    def case(space: Workspace) -> Probe:
        seq = space.copy(name)
        config = seq.parent / "config.yaml"
        config.write_text(text)
        return Probe(
            [
                "build",
                str(seq),
                "--out",
                str(_out_of(space, name)),
                "-c",
                str(config),
                "--labeler",
                "none",
            ],
            [seq],
            expect,
        )

    return case


_LAUGHS = "integrator:\n  voxel_size: &a [1,1,1,1,1,1,1,1,1]\n" + "".join(
    f"  {b}: &{b} [{', '.join(['*' + a] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi")
)


def weights_missing(space: Workspace) -> Probe:
    seq = space.copy("weights_missing")
    return Probe(
        [
            "build",
            str(seq),
            "--out",
            str(_out_of(space, "weights_missing")),
            "--weights",
            str(seq.parent / "nope.pt"),
        ],
        [seq],
        "no such checkpoint file",
    )


def weights_not_a_checkpoint(space: Workspace) -> Probe:
    seq = space.copy("weights_not_a_checkpoint")
    weights = seq.parent / "weights.pt"
    weights.write_text("these are not weights\n")
    return Probe(
        [
            "build",
            str(seq),
            "--out",
            str(_out_of(space, "weights_not_a_checkpoint")),
            "--weights",
            str(weights),
        ],
        [seq, weights],
        "not a checkpoint",
    )


def weights_foreign_config(space: Workspace) -> Probe:
    """A checkpoint of our format whose ``config`` entry is an object of a foreign class."""
    import torch

    seq = space.copy("weights_foreign_config")
    weights = seq.parent / "foreign.pt"
    payload = {
        "format": "mambamos",
        "version": 1,
        "config": _Foreign(),
        "state_dict": {"w": torch.zeros(1)},
    }
    torch.save(payload, weights)
    return Probe(
        [
            "build",
            str(seq),
            "--out",
            str(_out_of(space, "weights_foreign_config")),
            "--weights",
            str(weights),
            "--frames",
            "0:2",
        ],
        [seq, weights],
        "'config'",
    )


class _Foreign:
    """Stands for a class of a package the reader does not have."""


def device_cuda_on_cpu_torch(space: Workspace) -> Probe:
    seq = space.copy("device_cuda_on_cpu_torch")
    return Probe(
        [
            "build",
            str(seq),
            "--out",
            str(_out_of(space, "device_cuda_on_cpu_torch")),
            "--device",
            "cuda",
        ],
        [seq],
        "labeler.device 'cuda'",
    )


CASES: dict[str, Callable[[Workspace], Probe]] = {
    "poses --out SEQ --overwrite": poses_out_is_input,
    "poses --out SEQ/velodyne --overwrite": poses_out_in_scans,
    "build --out SEQ/velodyne --overwrite": build_out_in_scans,
    "build --out SEQ/labels --overwrite": build_out_in_labels,
    "build --out (folder holding SEQ) --overwrite": build_out_holds_input,
    "simulate OUT --config OUT/simulation.yaml": simulate_out_holds_config,
    "build --overwrite over foreign files": build_over_foreign_files,
    "poses --overwrite over foreign files": poses_over_foreign_files,
    "predict --out SEQ --overwrite": predict_out_is_input,
    "predict --overwrite over foreign files": predict_over_foreign_files,
    "predict --out under a file": predict_under_a_file,
    "train --out SEQ/run": train_out_in_data,
    "train --out over foreign files": train_over_foreign_files,
    "poses.txt -> /dev/zero": _device_file("poses.txt"),
    "poses.txt -> /dev/urandom": _device_file("poses.txt", "/dev/urandom"),
    "times.txt -> /dev/zero": _device_file("times.txt"),
    "calib.txt -> /dev/zero": _device_file("calib.txt"),
    "labels/000001.label -> /dev/zero": _device_file("labels/000001.label"),
    "poses.txt a FIFO": _fifo_file("poses.txt"),
    "labels/000001.label a FIFO": _fifo_file("labels/000001.label"),
    "--config a FIFO": fifo_config,
    "config: billion laughs": _config_case("laughs", _LAUGHS, "aliases"),
    "config: a 20,000-deep list": _config_case(
        "deep", "integrator: " + "[" * 20000 + "]" * 20000 + "\n", "nested deeper than"
    ),
    "config: voxel_size 1e9": _config_case(
        "voxel_huge", "integrator:\n  voxel_size: 1e9\n", "integrator.voxel_size"
    ),
    "config: voxel_size .inf": _config_case(
        "voxel_inf", "integrator:\n  voxel_size: .inf\n", "must be a finite number"
    ),
    "config: voxel_size true": _config_case(
        "voxel_bool", "integrator:\n  voxel_size: true\n", "must be a number, not True"
    ),
    "--weights missing": weights_missing,
    "--weights not a checkpoint": weights_not_a_checkpoint,
    "--weights with a foreign config object": weights_foreign_config,
    "--device cuda on a CPU torch": device_cuda_on_cpu_torch,
}
