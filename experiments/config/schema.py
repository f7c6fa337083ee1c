"""Typed configuration loaded from YAML, with one-line errors that name the file and the key.

Every section is a frozen dataclass; a field's ``metadata`` may give ``min``, ``max``,
``choices`` and ``inf`` (infinity allowed). Unknown keys, wrong types, non-finite numbers and
out-of-range values raise :class:`ConfigError`. This is the one boundary for user files:
:func:`read_yaml` decodes strictly, refuses aliases, duplicate keys and deep nesting, and bounds
the file's size, before anything reaches the simulators; error messages quote at most a short
excerpt of the offending value.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from pathlib import Path
from typing import Any

import yaml

from ...world.errors import InputError
from ...world.reading import read_capped


class ConfigError(InputError):
    """A malformed scenario, model file or command-line value."""


MAX_BYTES = 1 << 20  # a scenario, strategy or model file of more than 1 MiB is not one of ours
MAX_RESULT_BYTES = 256 << 20  # nor a results.json of more than 256 MiB (Table 1's is 0.3 MiB)
MAX_DEPTH = 32


def _cut(text: str, n: int) -> str:
    """``text`` at most ``n`` characters long, an ellipsis marking a cut."""
    return text if len(text) <= n else text[: n - 3] + "..."


def _fail(file: str, key: str, msg: str) -> ConfigError:
    return ConfigError(f"{file}: {_cut(key, 120) or '<top>'}: {msg}")


def short(v: Any, n: int = 40) -> str:
    """A value for an error message: its repr, cut to ``n`` characters (never the whole of a hostile input)."""
    if isinstance(v, str):
        text = repr(v[: n + 1])
    elif isinstance(v, (dict, list, tuple, set)):
        text = f"<{type(v).__name__} of {len(v)}>"
    else:
        text = repr(v)
    return _cut(text, n)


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
            raise _fail(file, _join(key, str(k)[:60]), f"unknown key; allowed: {', '.join(names)}")
    kwargs = {}
    for name, f in names.items():
        if name in data:
            kwargs[name] = _value(hints[name], data[name], f.metadata, file, _join(key, name))
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise _fail(file, key, _cut(str(e), 200)) from None  # our own words (a class's check), cut, not quoted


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
            raise _fail(file, key, f"expected a list of {n} numbers, got {short(v)}")
        return tuple(_value(a, x, meta, file, f"{key}[{i}]") for i, (a, x) in enumerate(zip(args, v, strict=True)))
    if origin is list:
        (a,) = typing.get_args(tp)
        if not isinstance(v, list):
            raise _fail(file, key, f"expected a list of {_type_name(a)}")
        return tuple(_value(a, x, meta, file, f"{key}[{i}]") for i, x in enumerate(v))
    if tp is bool:
        if not isinstance(v, bool):
            raise _fail(file, key, f"expected true or false, got {short(v)}")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise _fail(file, key, f"expected an integer, got {short(v)}")
    elif tp is float:
        if isinstance(v, str) and v.strip().lower() in ("inf", "infinity", ".inf") and meta.get("inf"):
            v = math.inf
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _fail(file, key, f"expected a number, got {short(v)}")
        try:
            v = float(v)
        except OverflowError:
            raise _fail(file, key, f"expected a finite number, got {short(v)}") from None
        if math.isnan(v) or (math.isinf(v) and not meta.get("inf")):
            raise _fail(file, key, f"expected a finite number, got {short(v)}")
    elif tp is str:
        if not isinstance(v, str):
            raise _fail(file, key, f"expected a string, got {short(v)}")
        if len(v) > 200:
            raise _fail(file, key, f"{short(v)} is longer than 200 characters")
    choices = meta.get("choices")
    if choices is not None and v not in choices:
        raise _fail(file, key, f"{short(v)} is not allowed; allowed: {', '.join(map(str, choices))}")
    lo, hi = meta.get("min"), meta.get("max")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        raise _fail(file, key, f"{short(v)} is out of range; allowed: {rng}")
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


class _Loader(yaml.SafeLoader):
    """Safe YAML with no aliases (no "billion laughs"), no duplicate keys and bounded nesting."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise yaml.constructor.ConstructorError(None, None, "aliases (*name) are not allowed", mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.constructor.ConstructorError(None, None, f"nested deeper than {MAX_DEPTH}", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                dup = key in seen
            except TypeError:
                raise yaml.constructor.ConstructorError(None, None, "a key must be a plain value", key_node.start_mark) from None
            if dup:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {short(key)}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def _int(loader: _Loader, node: Any) -> int:
    """YAML integers of at most 40 digits (Python refuses to convert more than 4300, with a traceback)."""
    digits = sum(ch.isdigit() for ch in str(node.value))
    if digits > 40:
        raise yaml.constructor.ConstructorError(None, None, f"an integer of {digits} digits", node.start_mark)
    return yaml.constructor.SafeConstructor.construct_yaml_int(loader, node)


_Loader.add_constructor("tag:yaml.org,2002:int", _int)
# Numbers in exponent form without a dot or an exponent sign (2.2e5, 1e6, 3E-2) are floats, as in YAML 1.2, JSON
# and Python; YAML 1.1, which PyYAML follows, would read them as strings, and a number would be refused as not one.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def parse_yaml(text: str, source: str = "<yaml>") -> Any:
    """Parse with :class:`_Loader`; any problem is one line naming ``source`` and the line."""
    try:
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "<top>"
        problem = str(getattr(e, "problem", None) or "not valid YAML")
        raise ConfigError(f"{source}: {where}: {problem[:120]}") from None
    except RecursionError:
        raise ConfigError(f"{source}: <top>: nested too deeply") from None


def read_json(path: Path, cap: int = MAX_RESULT_BYTES) -> Any:
    """A results file of this project: a regular file of at most ``cap`` bytes, strict JSON (no NaN)."""
    text = _text(Path(path), cap, "results file")
    try:
        return json.loads(text, parse_constant=_no_constant)
    except ValueError as e:
        raise ConfigError(f"{path}: not JSON ({str(e)[:100]})") from None
    except RecursionError:
        raise ConfigError(f"{path}: <top>: nested too deeply") from None


def _text(path: Path, cap: int, what: str) -> str:
    """A user's file as UTF-8 text, read through the one boundary."""
    data = read_capped(path, cap, what, ConfigError)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: byte {e.start}: not UTF-8 text") from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_yaml(path: Path) -> Any:
    """A user's YAML file: at most 1 MiB, UTF-8, no aliases, no duplicate keys."""
    return parse_yaml(_text(Path(path), MAX_BYTES, "YAML file"), str(path))
