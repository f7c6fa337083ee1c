"""Fields of the parameter dataclasses that carry what the scenario schema checks
(``experiments.config.schema``): a range, the allowed values, a line of documentation.

>>> from dataclasses import dataclass, fields
>>> @dataclass(frozen=True)
... class Hull:
...     mass: float = bounded(1.0, 0.01, 1e3, doc="kg")
...     shape: str = one_of("boat", ("boat", "raft"))
>>> [dict(f.metadata) for f in fields(Hull)]
[{'min': 0.01, 'max': 1000.0, 'doc': 'kg'}, {'choices': ('boat', 'raft')}]
"""

from __future__ import annotations

from dataclasses import field
from typing import Any


def bounded(default: Any, lo: float | None = None, hi: float | None = None, *, doc: str | None = None, inf: bool = False) -> Any:
    """A number in [lo, hi] (either end open when None); ``inf``: infinity is allowed too."""
    meta: dict[str, Any] = {}
    if lo is not None:
        meta["min"] = lo
    if hi is not None:
        meta["max"] = hi
    if inf:
        meta["inf"] = True
    if doc is not None:
        meta["doc"] = doc
    return field(default=default, metadata=meta)


def one_of(default: Any, choices: tuple, *, doc: str | None = None) -> Any:
    """One of ``choices`` (for a tuple-valued field: each element one of them)."""
    return field(default=default, metadata={"choices": choices, **({"doc": doc} if doc is not None else {})})


def documented(default: Any, doc: str) -> Any:
    """A field with a line of documentation and no range (a switch, a name)."""
    return field(default=default, metadata={"doc": doc})
