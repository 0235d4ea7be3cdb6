"""Dotted paths into nested configuration data: ``disturbances.wind.dryden.w20_mps``.

A path is a sequence of keys separated by dots; a key that is a whole number indexes a list
(0-based: ``initial.positions_m.0.2`` is the first agent's initial z). Used by
:meth:`quadswarm.config.Scenario.with_changes` and by sweep specs.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

__all__ = ["apply_changes", "get_path", "set_path", "split_path"]


def split_path(path: str) -> list[str | int]:
    """Keys of a dotted path; whole-number keys become list indices."""
    if not isinstance(path, str) or not path or any(not k for k in path.split(".")):
        raise ValueError(f"{path!r} is not a dotted path (keys separated by single dots)")
    return [int(k) if k.isascii() and k.isdigit() else k for k in path.split(".")]  # not '²'


def get_path(data: Any, path: str) -> Any:
    """The value at ``path`` in nested dicts and lists; ``ValueError`` naming the path if absent."""
    value = data
    for depth, key in enumerate(split_path(path)):
        value = _child(value, key, path, depth)
    return value


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` to ``value`` in place. Missing or ``None`` sections on the way become empty
    dicts (so ``disturbances.wind.dryden.w20_mps`` switches the Dryden section on); a list
    index must exist."""
    keys = split_path(path)
    node: Any = data
    for depth, key in enumerate(keys[:-1]):
        if isinstance(node, dict) and node.get(key) is None and isinstance(key, str):
            if isinstance(keys[depth + 1], int):
                raise ValueError(f"{path}: {_prefix(keys, depth + 1)} is not set (null): it "
                                 "has no item to change; give the whole list")
            node[key] = {}
        node = _child(node, key, path, depth)
    last = keys[-1]
    if isinstance(node, list):
        _child(node, last, path, len(keys) - 1)  # index check
    elif not isinstance(node, dict):
        raise ValueError(f"{path}: {_prefix(keys, len(keys) - 1)} is a value, not a section")
    node[last] = value


def apply_changes(data: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``data`` (tuples become lists) with every ``path: value`` of ``changes``
    set, in order."""
    if not isinstance(changes, Mapping):
        raise ValueError(f"changes must be a mapping of dotted paths to values, got "
                         f"{type(changes).__name__}")
    out = _copy(data)
    for path, value in changes.items():
        set_path(out, path, copy.deepcopy(value))
    return out


def _copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_copy(v) for v in value]
    return copy.deepcopy(value)


def _child(node: Any, key: str | int, path: str, depth: int) -> Any:
    where = _prefix(split_path(path), depth)
    if isinstance(node, list):
        if not isinstance(key, int):
            raise ValueError(f"{path}: {where} is a list; index it with a number from 0 to "
                             f"{len(node) - 1}")
        if key >= len(node):
            raise ValueError(f"{path}: index {key} out of range ({where} has {len(node)} items)")
        return node[key]
    if isinstance(node, dict):
        if key not in node:
            raise ValueError(f"{path}: no field {key!r} in {where}")
        return node[key]
    raise ValueError(f"{path}: {where} is a value, not a section")


def _prefix(keys: list[str | int], depth: int) -> str:
    return ".".join(str(k) for k in keys[:depth]) or "the top level"
