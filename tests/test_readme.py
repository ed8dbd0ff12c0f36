"""The README's first screen (issue 30): its commands exist as written, its picture is there."""

from __future__ import annotations

import re
from pathlib import Path

from typer.main import get_command

from staticmap.cli import app

ROOT = Path(__file__).resolve().parents[1]


def first_block() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```bash\n(.*?)```", text, re.S).group(1)
    return [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]


def test_the_first_commands_are_set_up_activate_and_three_staticmap_commands():
    commands = first_block()
    assert commands[0] == "bash scripts/setup.sh" and (ROOT / "scripts" / "setup.sh").is_file()
    assert commands[1] == "source .venv/bin/activate"
    known = set(get_command(app).commands)
    used = [line.split()[1] for line in commands[2:]]
    assert used == ["demo", "build", "view"] and set(used) <= known


def test_the_picture_of_a_real_build_and_the_speed_command_are_there():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    picture = re.search(r"!\[[^\]]*\]\((docs/images/kitti360_report\.png)\)", text).group(1)
    assert (ROOT / picture).stat().st_size > 50_000
    assert "idle" in text and "benchmarks/bench_pipeline.py" in text
    assert (ROOT / "benchmarks" / "bench_pipeline.py").is_file()
