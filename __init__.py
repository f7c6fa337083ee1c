"""Anytime learning (Grefenstette & Ramsey, 1992): SAMUEL learns on a kinematic model while an
execution system plays its strategies in a Pymunk world, and a monitor keeps the model honest.

The API (``load_scenario``, ``learn``, ``evaluate``, ``diagnose``, ``run_study``; see
``anytime_learning.experiments.api``) loads its modules when first used, so ``import anytime_learning``
stays light. Importing the package registers the Gymnasium environment ``anytime_learning/Tracking-v0``
with Gymnasium, now if it is loaded and otherwise once it is.
"""

from __future__ import annotations

import copy
import importlib
import importlib.abc
import importlib.util
import sys
from typing import Any

__version__ = "0.2.0"
__all__ = ["default_strategies", "diagnose", "evaluate", "learn", "load_scenario", "run_study"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module(".experiments.api", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])


class _RegisterAfterImport(importlib.abc.MetaPathFinder):
    """Finds ``gymnasium`` as the finders after it do, and hands back a copy of that spec whose loader registers
    the environment once the module has run. It stays on ``sys.meta_path`` (a probe such as ``find_spec`` must
    not switch it off) and does nothing after the registration or for any other module."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != "gymnasium" or _REGISTERED:
            return None
        for finder in [f for f in sys.meta_path if f is not self]:
            find = getattr(finder, "find_spec", None)
            spec = find(fullname, path, target) if find is not None else None
            if spec is not None:
                if spec.loader is None or not hasattr(spec.loader, "exec_module"):
                    return spec
                spec = copy.copy(spec)
                spec.loader = _Registering(spec.loader)
                return spec
        return None


class _Registering(importlib.abc.Loader):
    """Another loader's module, then the registration; everything else is the other loader's."""

    def __init__(self, loader: Any) -> None:
        self._loader = loader

    def create_module(self, spec: Any) -> Any:
        return self._loader.create_module(spec)

    def exec_module(self, module: Any) -> None:
        self._loader.exec_module(module)
        if module.__name__ == "gymnasium":
            _register(module)

    def __getattr__(self, name: str) -> Any:  # resources, source, code: the wrapped loader's
        if name == "_loader":  # not set yet (a copy being made): no recursion
            raise AttributeError(name)
        return getattr(self._loader, name)


_REGISTERED = False


def _register(gym: Any) -> None:
    global _REGISTERED
    from .experiments.peer.registration import register

    register(gym)
    _REGISTERED = True


if "gymnasium" in sys.modules:
    _register(sys.modules["gymnasium"])
elif not any(type(f).__name__ == "_RegisterAfterImport" for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterImport())
