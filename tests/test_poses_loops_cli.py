"""``staticmap poses --loops``: the candidate sources chosen on the command line, counted per
source in trajectory.json."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from staticmap.cli import app


@pytest.fixture(scope="module")
def simulated(simulated_sequence):
    return simulated_sequence(12)


@pytest.mark.parametrize(
    "sources, expected",
    [
        # over 5 s each: the default run keeps one source (both are counted the same way)
        pytest.param(None, {"map_closures", "proximity"}, marks=pytest.mark.slow),
        pytest.param("proximity", {"proximity"}, marks=pytest.mark.slow),
        ("map_closures", {"map_closures"}),
    ],
)
def test_loops_option_picks_the_sources_counted_in_trajectory_json(
    simulated, tmp_path, sources, expected
):
    out = tmp_path / "run"
    extra = [] if sources is None else ["--loops", sources]
    result = CliRunner().invoke(app, ["poses", str(simulated), "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "trajectory.json").read_text())
    assert summary["loop_sources"] == (sources or "both")
    assert set(summary["candidate_sources"]) == expected
    for count in summary["candidate_sources"].values():
        assert set(count) == {"candidates", "verified", "used"}
        assert count["candidates"] >= count["verified"] >= count["used"] >= 0
    assert summary["config"]["loops"]["sources"] == (sources or "both")


def test_an_unknown_source_is_refused(simulated, tmp_path):
    result = CliRunner().invoke(
        app, ["poses", str(simulated), "--out", str(tmp_path / "run"), "--loops", "gps"]
    )
    assert result.exit_code != 0
    assert not (tmp_path / "run").exists()
