"""Strict construction of small frozen dataclasses from untrusted mappings (TOML tables, JSON payloads).

Fields declare their constraints in ``metadata`` (``min``, ``max``, ``exclusive_min``, ``choices``, ``doc``);
:func:`build` checks names, types and ranges and raises :class:`ConfigError` naming the exact field,
the value and what was expected, with a "did you mean" for misspelt keys.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from swarm.ids import is_id

__all__ = ["ConfigError", "as_identifier", "as_number", "as_point", "build", "check_keys", "spec"]

T = TypeVar("T")


class ConfigError(ValueError):
    """Bad input; ``where`` is a dotted path such as ``robots[2].planner.prt``."""

    def __init__(self, where: str, message: str):
        self.where = where
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)


def read_text(path: Path, kind: str, error: type[Exception]) -> str:
    """The text of a UTF-8 file; else ``error`` with one line naming the file and what is wrong (``kind``: "a scenario
    file", shown when the path is a directory)."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not {kind}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None


def spec(default: Any = dataclasses.MISSING, *, doc: str = "", **constraints: Any) -> Any:
    """A dataclass field with constraints (``min``, ``max``, ``exclusive_min``, ``choices``)."""
    return dataclasses.field(default=default, metadata={"doc": doc, **constraints})


def check_keys(table: Mapping[str, Any], allowed: typing.Iterable[str], where: str) -> None:
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            close = (
                difflib.get_close_matches(str(key), allowed, n=1)
                or [a for a in allowed if a.startswith(str(key)) or str(key).startswith(a)][:1]
            )
            hint = f"; did you mean {close[0]!r}?" if close else f" (known: {', '.join(allowed)})"
            raise ConfigError(_join(where, str(key)), f"unknown key{hint}")


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _type_name(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "array", dict: "table"}.get(
        type(value), type(value).__name__
    )


def as_number(value: Any, where: str, *, integer: bool = False) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(
            where, f"expected {'an integer' if integer else 'a number'}, got {_type_name(value)} {value!r}"[:200]
        )
    if integer:
        if isinstance(value, float):
            if not value.is_integer():
                raise ConfigError(where, f"expected an integer, got {value!r}")
            value = int(value)
        return value
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(where, f"expected a finite number, got {value!r}")
    return value


def as_point(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ConfigError(where, f"expected a point [x, y], got {_type_name(value)} {value!r}"[:200])
    return (as_number(value[0], f"{where}[0]"), as_number(value[1], f"{where}[1]"))


def as_identifier(value: Any, where: str) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    if not is_id(value):
        raise ConfigError(
            where,
            f"expected an id of letters, digits, '_', '-', '.' (1-64 chars, no '/', '*', '$'), got {value!r}"[:200],
        )
    return value


def _convert(value: Any, annotation: Any, where: str) -> Any:
    origin = typing.get_origin(annotation)
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(where, f"expected true or false, got {_type_name(value)} {value!r}"[:200])
        return value
    if annotation is int:
        return as_number(value, where, integer=True)
    if annotation is float:
        return as_number(value, where)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(where, f"expected a string, got {_type_name(value)} {value!r}"[:200])
        return value
    if origin is tuple and typing.get_args(annotation) == (float, float):
        return as_point(value, where)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], where)
    raise TypeError(f"unsupported field type {annotation!r} at {where}")  # a bug in our dataclass, not in input


def _check_range(value: Any, meta: Mapping[str, Any], where: str) -> None:
    if value is None:
        return
    if "choices" in meta and value not in meta["choices"]:
        raise ConfigError(where, f"expected one of {', '.join(map(repr, meta['choices']))}, got {value!r}"[:200])
    if "min" in meta and value < meta["min"]:
        raise ConfigError(where, f"must be >= {meta['min']}, got {value!r}")
    if "exclusive_min" in meta and value <= meta["exclusive_min"]:
        raise ConfigError(where, f"must be > {meta['exclusive_min']}, got {value!r}")
    if "max" in meta and value > meta["max"]:
        raise ConfigError(where, f"must be <= {meta['max']}, got {value!r}")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """A class's field types, resolved once (a 1000-robot scenario builds its robots' tables a thousand times)."""
    return typing.get_type_hints(cls)


def build(cls: type[T], table: Mapping[str, Any] | None, where: str = "", **fixed: Any) -> T:
    """Build ``cls`` from ``table``; ``fixed`` values are set by the caller and are not keys of the table."""
    table = {} if table is None else table
    if not isinstance(table, Mapping):
        raise ConfigError(where, f"expected a table, got {_type_name(table)}")
    hints = _hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init and f.name not in fixed and not f.name.startswith("_")]
    check_keys(table, [f.name for f in fields], where)
    values: dict[str, Any] = dict(fixed)
    for f in fields:
        here = _join(where, f.name)
        if f.name in table:
            value = _convert(table[f.name], hints[f.name], here)
        elif f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            value = f.default_factory()  # type: ignore[misc]
        else:
            raise ConfigError(here, "missing required key")
        _check_range(value, f.metadata, here)
        values[f.name] = value
    return cls(**values)


def to_table(obj: Any) -> dict[str, Any]:
    """The inverse of :func:`build` for flat dataclasses (points become lists)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.name.startswith("_"):
            continue
        value = getattr(obj, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out
