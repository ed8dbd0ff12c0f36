"""Config files read within bounds: a size limit, a depth limit, and aliases that cannot explode.

YAML anchors and aliases let a few hundred bytes stand for billions of nodes ("billion
laughs"), and a deeply nested list overflows the recursive composer. Configs are small and
shallow, so the loader refuses what no config needs: more than :data:`MAX_DEPTH` levels,
more than :data:`MAX_ALIASES` aliases, or more than :data:`MAX_NODES` values once the aliases
are expanded (counted without expanding them).
"""

from __future__ import annotations

from pathlib import Path

import yaml

from mambamos.files.reading import read_bytes
from staticmap.errors import DataError

MAX_DEPTH = 32
MAX_ALIASES = 100
MAX_NODES = 10_000


class _TooComplex(Exception):
    pass


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with a nesting depth and an alias count."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent, index):  # noqa: ANN001 - PyYAML's signature
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _TooComplex(f"more than {MAX_ALIASES} aliases (*name)")
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooComplex(f"nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(value: object, sizes: dict[int, int], open_ids: set[int]) -> int:
    """Values ``value`` stands for with every alias expanded (shared parts counted once each
    time they are used, computed once); a value that contains itself raises."""
    if not isinstance(value, (dict, list)):
        return 1
    key = id(value)
    if key in sizes:
        return sizes[key]
    if key in open_ids:
        raise _TooComplex("a value that contains itself (a recursive alias)")
    open_ids.add(key)
    parts = [*value.keys(), *value.values()] if isinstance(value, dict) else value
    total = 1
    for part in parts:
        total += _expanded_size(part, sizes, open_ids)
        if total > MAX_NODES:
            raise _TooComplex(f"more than {MAX_NODES:,} values once its aliases are expanded")
    open_ids.discard(key)
    sizes[key] = total
    return total


def load_yaml(path: str | Path) -> object:
    """The YAML document in ``path`` (a regular file of at most 1 MiB), checked as above."""
    try:
        text = read_bytes(path, "config").decode("utf-8")
    except UnicodeDecodeError:
        raise DataError(path, "cannot read the config: not UTF-8 text (a binary file?)") from None
    try:
        loader = _BoundedLoader(text)
        try:
            document = loader.get_single_data()
        finally:
            loader.dispose()
        _expanded_size(document, {}, set())
    except _TooComplex as error:
        raise DataError(
            path, f"cannot read the config: {error}; a config needs none of that"
        ) from None
    except yaml.YAMLError as error:
        raise DataError(path, f"cannot read the config: {error}") from None
    return document
