"""One seed per run, one independent generator per component (never global randomness)."""

from __future__ import annotations

import numpy as np

COMPONENTS = ("episodes", "strategies", "policy", "learner", "monitor", "execution", "evaluation", "diagnosis", "observation")


def generator(seed: int, component: str, *more: int) -> np.random.Generator:
    """The generator of ``component`` for ``seed``; adding components never shifts the others."""
    key = (COMPONENTS.index(component), *more)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))
