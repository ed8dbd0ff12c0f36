"""Only default.pt is package data; the older weights (v1, v2, v3) live in the repository's
top-level weights/ folder, found by name from a source checkout and by path anywhere."""

from pathlib import Path

import pytest
import tomllib

from mambamos import weights

ROOT = Path(__file__).resolve().parents[1]


def test_only_the_default_weights_are_package_data():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert pyproject["tool"]["setuptools"]["package-data"]["mambamos"] == ["weights/default.pt"]
    assert weights.shipped_names() == ["default"]


@pytest.mark.parametrize("name", weights.FORMER_NAMES)
def test_an_older_name_resolves_to_the_repository_folder(name):
    assert weights.resolve_weights(name) == ROOT / "weights" / f"{name}.pt"
    assert weights.resolve_weights(ROOT / "weights" / f"{name}.pt").exists()


def test_an_older_name_without_the_folder_says_where_the_file_lives(monkeypatch, tmp_path):
    monkeypatch.setattr(weights, "REPOSITORY_WEIGHTS_DIR", tmp_path / "absent")
    with pytest.raises(Exception, match=r"weights/v2\.pt"):
        weights.resolve_weights("v2")
