"""staticmap.config: YAML over defaults, overrides over YAML; None in overrides means "not given"."""

from __future__ import annotations

from staticmap.config import given_values, load_config
from staticmap.pipeline.config import BuildConfig


def test_given_values_drops_none_at_every_depth():
    overrides = {
        "labeler": {"name": None, "stride": 2},
        "poses": {"source": None},
        "top": None,
        "deep": {"a": {"b": None}},
    }
    assert given_values(overrides) == {"labeler": {"stride": 2}}


def test_a_left_out_option_keeps_the_file_value(tmp_path):
    config = tmp_path / "build.yaml"
    config.write_text("labeler:\n  name: oracle\n  stride: 3\nposes:\n  source: ground-truth\n")
    settings = load_config(
        BuildConfig,
        config,
        labeler={"name": None, "stride": 2},
        poses={"source": None},
        output={"format": None},
    )
    assert settings.labeler.name == "oracle"  # nested None: not given
    assert settings.labeler.stride == 2  # given: overrides the file
    assert settings.poses.source == "ground-truth"
    assert settings.output.format == BuildConfig().output.format
