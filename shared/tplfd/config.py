"""Configuration files and command-line overrides for the per-stage config dataclasses.

A config file is TOML with one table per stage, e.g.::

    [grouping]
    eps = 0.05
    [relevance]
    n_relevant = 2
    [vision]
    detector = "orb"

and every command that takes ``--config FILE`` also takes ``--set stage.field=value`` (repeatable),
applied after the file. Values given with ``--set`` are parsed as TOML values (``3``, ``0.1``,
``"sift"``, ``true``, ``[2, 8]``) and fall back to a plain string.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import pathlib
import tomllib
import typing
from typing import Any

from tplfd.errors import InputError


def load_toml(path: str | pathlib.Path | None) -> dict[str, Any]:
    """Read a TOML config file (None: an empty config); InputError names a missing or bad file."""
    if path is None:
        return {}
    path = pathlib.Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: config file not found") from None
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML: {error}") from None


def apply_overrides(tables: dict[str, Any], assignments: list[str]) -> dict[str, Any]:
    """Merge ``stage.field=value`` assignments into a nested dict (a copy is returned)."""
    merged = {key: dict(value) if isinstance(value, dict) else value for key, value in tables.items()}
    for assignment in assignments:
        name, sep, raw = assignment.partition("=")
        if not sep or "." not in name:
            raise InputError(f"--set {assignment!r}: expected stage.field=value, e.g. grouping.eps=0.06")
        stage, field = name.strip().split(".", 1)
        merged.setdefault(stage, {})[field] = _parse_value(raw.strip())
    return merged


def apply_path_overrides(table: dict[str, Any], assignments: list[str]) -> dict[str, Any]:
    """Merge ``path=value`` assignments into a nested dict (a copy is returned): each dot of the
    path goes down one table, e.g. ``task=glue``, ``cell.projection="top_view"``."""
    merged = copy.deepcopy(table)
    for assignment in assignments:
        name, sep, raw = assignment.partition("=")
        path = name.strip().split(".")
        if not sep or not all(path):
            raise InputError(f"--set {assignment!r}: expected field=value or table.field=value, e.g. "
                             "cell.projection=top_view")
        inner = merged
        for key in path[:-1]:
            inner = inner.setdefault(key, {})
            if not isinstance(inner, dict):
                raise InputError(f"--set {assignment!r}: {key} is a value, not a table")
        inner[path[-1]] = _parse_value(raw.strip())
    return merged


def build(base: Any, table: dict[str, Any] | None, section: str) -> Any:
    """A copy of the dataclass instance ``base`` with the fields of ``table``; an unknown field is
    an InputError naming it."""
    cls = type(base)
    table = dict(table or {})
    names = {field.name for field in dataclasses.fields(cls)}
    unknown = sorted(set(table) - names)
    if unknown:
        raise InputError(f"[{section}] has unknown field(s) {unknown}; known: {sorted(names)}")
    hints = typing.get_type_hints(cls)
    for key, value in table.items():
        if isinstance(value, list) and "tuple" in str(hints.get(key, "")):
            table[key] = tuple(value)
    try:
        return dataclasses.replace(base, **table)
    except TypeError as error:
        raise InputError(f"[{section}]: {error}") from None


def to_toml(tables: dict[str, dict[str, Any]]) -> str:
    """TOML text of ``{table: {field: value}}`` that :func:`load_toml` reads back to the same values.

    Values: str, bool, int, float, lists/tuples of them; None (TOML has no null) is written as a
    comment, so the field keeps its default when the file is read.
    """
    lines: list[str] = []
    for table, fields in tables.items():
        lines += ["" if lines else None, f"[{table}]"]
        for field, value in fields.items():
            lines.append(f"# {field} = (none)" if value is None else f"{field} = {_toml_value(value, field)}")
    return "\n".join(line for line in lines if line is not None) + "\n"


def _toml_value(value: Any, field: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, field) for v in value) + "]"
    raise InputError(f"{field}: a {type(value).__name__} has no TOML form")


def _parse_value(raw: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw
