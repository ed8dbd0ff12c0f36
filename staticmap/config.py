"""Config helpers: pydantic sections, YAML override, the effective config saved with every run."""

from __future__ import annotations

import difflib
import math
import typing
from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from staticmap.config_yaml import load_yaml
from staticmap.errors import DataError

ConfigT = TypeVar("ConfigT", bound=BaseModel)


def load_config(model: type[ConfigT], path: str | Path | None = None, **overrides) -> ConfigT:
    """Defaults of ``model``, updated by a YAML file (nested sections merge), then by ``overrides``.

    ``None`` in ``overrides``, at any depth, means "not given" (a CLI option left out) and keeps
    what the file or the defaults say; in the file, ``null`` is a value like any other."""
    values: dict = {}
    if path is not None:
        path = Path(path)
        loaded = load_yaml(path) or {}
        if not isinstance(loaded, dict):
            raise DataError(path, "a config file must hold a mapping of sections")
        values = loaded
    values = _merge(values, given_values(overrides))
    _check_keys(model, values, path, "")
    try:
        return model.model_validate(values)
    except ValidationError as error:
        raise DataError(path, f"invalid config: {validation_message(error)}") from None


def validation_message(error: ValidationError) -> str:
    """pydantic's errors on one line, each as ``key: message (got value)``, without its links."""
    parts = []
    for item in error.errors():
        where = ".".join(str(part) for part in item["loc"]) or "config"
        got = item.get("input")
        shown = "" if isinstance(got, (dict, list)) else f" (got {got!r})"
        parts.append(f"{where}: {item['msg']}{shown}")
    return "; ".join(parts)


def dump_config(config: BaseModel) -> str:
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)


def write_config(config: BaseModel, path: str | Path) -> None:
    """Save the effective config (atomically) next to a run's outputs."""
    from mambamos.files.atomic import write_text

    write_text(path, dump_config(config))


def _check_keys(model: type[BaseModel], values: dict, path: Path | None, where: str) -> None:
    """Unknown keys are errors (pydantic would drop ``voxel_sise`` silently), with the
    nearest known name as a suggestion."""
    fields = model.model_fields
    for key, value in values.items():
        name = f"{where}{key}"
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1, cutoff=0.6)
            hint = (
                f"did you mean {where + close[0]!r}?"
                if close
                else f"known keys here: {', '.join(fields)}"
            )
            raise DataError(path, f"unknown config key {name!r}; {hint}")
        section = _model_of(fields[key].annotation)
        if section is not None and isinstance(value, dict):
            _check_keys(section, value, path, f"{name}.")
        else:
            _check_number(fields[key].annotation, value, path, name)


def _check_number(annotation, value, path: Path | None, name: str) -> None:
    """Numbers are numbers: ``true`` is not 1.0 (pydantic would take it), and a float setting
    must be finite (``.inf`` as a voxel size built a one-point map)."""
    kinds = _leaf_types(annotation)
    if isinstance(value, (list, tuple)):
        for item in value:
            _check_number(_item_annotation(annotation), item, path, name)
        return
    if isinstance(value, bool) and bool not in kinds and kinds & {int, float}:
        raise DataError(path, f"config key {name!r} must be a number, not {value!r}")
    if isinstance(value, float) and float in kinds and not math.isfinite(value):
        raise DataError(path, f"config key {name!r} must be a finite number, not {value!r}")


def _leaf_types(annotation) -> set:
    """The plain types an annotation admits (``float | None`` -> {float, NoneType})."""
    if isinstance(annotation, type):
        return {annotation}
    return {kind for arg in typing.get_args(annotation) for kind in _leaf_types(arg)}


def _item_annotation(annotation):
    """The element type of a ``tuple[float, ...]`` / ``list[int]`` annotation (else itself)."""
    for candidate in (annotation, *typing.get_args(annotation)):
        if typing.get_origin(candidate) in (list, tuple):
            args = [arg for arg in typing.get_args(candidate) if arg is not Ellipsis]
            return typing.Union[tuple(args)] if args else object
    return annotation


def _model_of(annotation) -> type[BaseModel] | None:
    """The BaseModel a field holds (also inside Optional[...]), else None."""
    candidates = typing.get_args(annotation) or (annotation,)
    for candidate in candidates:
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def given_values(overrides: dict) -> dict:
    """``overrides`` without the entries that are ``None`` at any depth, and without sections
    left empty by that."""
    given = {}
    for key, value in overrides.items():
        if isinstance(value, dict):
            value = given_values(value)
            if not value:
                continue
        if value is not None:
            given[key] = value
    return given


def _merge(base: dict, update: dict) -> dict:
    merged = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged
