"""Hand-written default strategies, and random strategies.

The defaults give a minimal competence (approach the target, slow down near it); they are
written in the same human-readable form as strategy files.
"""

from __future__ import annotations

import numpy as np

from .rules import MAX_RULES, SIZES, Strategy, from_dict
from .sensors import N_SENSORS, SENSORS, SPEEDS, TURNS_DEG

# Turn toward the target: bearing sector (deg, counter-clockwise) -> turn (deg).
_TOWARD = {0: 0, 45: 45, 90: 90, 135: 90, 180: 90, 225: -90, 270: -90, 315: -45}


def _steer(bands: list[tuple[list[int], int]], name: str) -> Strategy:
    rules = []
    for rng_, speed in bands:
        for bearing, turn in _TOWARD.items():
            rules.append({"if": {"range": rng_, "bearing": [bearing, bearing]}, "then": {"turn": turn, "speed": speed}})
    return from_dict({"name": name, "rules": rules}, f"<default {name}>")


def default_strategies() -> list[Strategy]:
    """Three naive hand-written strategies: turn toward the target, at a speed set by range only."""
    return [
        _steer([([0, 3000], 300)], "pursue"),
        _steer([([0, 3000], 150)], "pursue-slow"),
        _steer([([0, 1000], 300), ([1250, 3000], 450)], "close-in"),
    ]


def random_strategy(rng: np.random.Generator, n_rules: int = 16, any_p: float = 0.5, name: str = "random") -> Strategy:
    """Rules with random intervals (each condition 'any' with probability ``any_p``) and actions."""
    n_rules = min(n_rules, MAX_RULES)
    a = rng.integers(0, SIZES, size=(n_rules, N_SENSORS))
    b = rng.integers(0, SIZES, size=(n_rules, N_SENSORS))
    cyclic = np.array([s.cyclic for s in SENSORS])
    lo = np.where(cyclic, a, np.minimum(a, b))
    hi = np.where(cyclic, b, np.maximum(a, b))
    free = rng.random((n_rules, N_SENSORS)) < any_p
    lo = np.where(free, 0, lo)
    hi = np.where(free, SIZES - 1, hi)
    turn = rng.integers(0, len(TURNS_DEG), n_rules)
    speed = rng.integers(0, len(SPEEDS), n_rules)
    return Strategy(lo, hi, turn, speed, name=name)
