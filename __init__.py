"""Anytime learning (Grefenstette & Ramsey, 1992): SAMUEL learns on a kinematic model while an
execution system plays its strategies in a Pymunk world, and a monitor keeps the model honest.

The API (``load_scenario``, ``learn``, ``evaluate``, ``diagnose``, ``run_study``; see
``anytime_learning.experiments.api``) loads its modules when first used, so ``import anytime_learning``
stays light. Importing the package registers the Gymnasium environment ``anytime_learning/Tracking-v0``
with Gymnasium, now if it is loaded and otherwise once it is.
"""

from __future__ import annotations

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
    """Finds ``gymnasium`` as the other finders do, and registers the environment once its module has run."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)  # once, and never in the way of the real finders below
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module: Any) -> None:
            run(module)
            _register(module)

        spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def _register(gym: Any) -> None:
    from .experiments.peer.registration import register

    register(gym)


if "gymnasium" in sys.modules:
    _register(sys.modules["gymnasium"])
elif not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterImport())
