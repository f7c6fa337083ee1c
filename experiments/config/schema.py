"""Typed configuration loaded from YAML, with one-line errors that name the file and the key.

Every section is a frozen dataclass; a field's ``metadata`` may give ``min``, ``max`` and
``choices``. Unknown keys, wrong types and out-of-range values raise :class:`ConfigError`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """Bad input; ``str(e)`` is the one line a user sees."""


def _fail(file: str, key: str, msg: str) -> ConfigError:
    return ConfigError(f"{file}: {key or '<top>'}: {msg}")


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def build(cls: type, data: Any, file: str = "<config>", key: str = "") -> Any:
    """Make ``cls`` from a parsed YAML mapping, checking every key against the dataclass."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _fail(file, key, f"expected a mapping with keys {', '.join(f.name for f in dataclasses.fields(cls))}")
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    for k in data:
        if k not in names:
            raise _fail(file, _join(key, str(k)), f"unknown key; allowed: {', '.join(names)}")
    kwargs = {}
    for name, f in names.items():
        if name in data:
            kwargs[name] = _value(hints[name], data[name], f.metadata, file, _join(key, name))
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise _fail(file, key, str(e)) from None


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def _value(tp: Any, v: Any, meta: Any, file: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None:
            return None
        return _value(args[0], v, meta, file, key)
    if dataclasses.is_dataclass(tp):
        return build(tp, v, file, key)
    if origin is tuple and typing.get_args(tp)[-1:] == (Ellipsis,):
        (a, _) = typing.get_args(tp)
        if not isinstance(v, list):
            raise _fail(file, key, f"expected a list of {_type_name(a)}")
        return tuple(_value(a, x, meta, file, f"{key}[{i}]") for i, x in enumerate(v))
    if origin is tuple:
        args = typing.get_args(tp)
        n = len(args)
        if not isinstance(v, list) or len(v) != n:
            raise _fail(file, key, f"expected a list of {n} numbers")
        return tuple(_value(a, x, {}, file, f"{key}[{i}]") for i, (a, x) in enumerate(zip(args, v, strict=True)))
    if origin is list:
        (a,) = typing.get_args(tp)
        if not isinstance(v, list):
            raise _fail(file, key, f"expected a list of {_type_name(a)}")
        return tuple(_value(a, x, meta, file, f"{key}[{i}]") for i, x in enumerate(v))
    if tp is bool:
        if not isinstance(v, bool):
            raise _fail(file, key, f"expected true or false, got {v!r}")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise _fail(file, key, f"expected an integer, got {v!r}")
    elif tp is float:
        if isinstance(v, str) and v.strip().lower() in ("inf", "infinity", ".inf"):
            v = math.inf
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
            raise _fail(file, key, f"expected a number, got {v!r}")
        v = float(v)
    elif tp is str:
        if not isinstance(v, str):
            raise _fail(file, key, f"expected a string, got {v!r}")
    choices = meta.get("choices")
    if choices is not None and v not in choices:
        raise _fail(file, key, f"{v!r} is not allowed; allowed: {', '.join(map(str, choices))}")
    lo, hi = meta.get("min"), meta.get("max")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        raise _fail(file, key, f"{v!r} is out of range; allowed: {rng}")
    return v


def to_dict(obj: Any) -> Any:
    """A dataclass tree as plain YAML/JSON data (the resolved configuration)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(x) for x in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return "inf"
    return obj


def read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "<top>"
        raise ConfigError(f"{path}: {where}: not valid YAML") from None
