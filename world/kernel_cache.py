"""Numba's disk cache, keyed on every kernel source of the package, not on one file.

Numba keys a cached kernel on its own file's contents only. The kernels inline functions of other files (the
task's sensing in the model's playout, the model's step in the learner's loop), so an edit to ``task.py`` left
stale machine code in ``playout.py``'s cache: results from code that is no longer there. Here a kernel's stamp
is a hash of all the package's kernel folders, so any edit there compiles every kernel again, once.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from numba.core import caching

ROOT = Path(__file__).resolve().parent.parent  # the package: its folders world, agents, learning, ...
FOLDERS = ("world", "agents", "learning")  # where kernels, and what they inline, live


@lru_cache(maxsize=1)
def source_stamp() -> bytes:
    """A hash of the kernel folders' Python sources (their paths and contents)."""
    h = hashlib.sha256()
    for folder in FOLDERS:
        for p in sorted((ROOT / folder).glob("*.py")):
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.digest()


def _ours(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().parent.parent == ROOT and Path(py_file).resolve().parent.name in FOLDERS
    except OSError:
        return False


class _PackageStamp:
    """For the package's own files: the package's stamp; any other function goes to numba's own locators."""

    def get_source_stamp(self) -> bytes:
        return source_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):  # numba's signature
        return super().from_function(py_func, py_file) if _ours(py_file) else None


BASES = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)  # numba's order
LOCATORS = tuple(type(f"Package{base.__name__}", (_PackageStamp, base), {}) for base in BASES)


def register() -> None:
    """Put the package's locators first in numba's list (once): before any of its kernels is decorated."""
    classes = caching.CacheImpl._locator_classes
    if not any(getattr(c, "__name__", "").startswith("Package") and issubclass(c, _PackageStamp) for c in classes):
        classes[:0] = list(LOCATORS)
