"""Selection: stochastic universal sampling over fitness, or over linear ranks."""

from __future__ import annotations

import numpy as np


def sus(rng: np.random.Generator, weights: np.ndarray, n: int) -> np.ndarray:
    """``n`` indices drawn with one spin of ``n`` evenly spaced pointers (Baker 1987).

    >>> sus(np.random.default_rng(0), np.array([1.0, 0.0, 3.0]), 4).tolist()
    [0, 2, 2, 2]
    """
    w = np.maximum(np.asarray(weights, float), 0.0)
    total = w.sum()
    if total <= 0:
        w, total = np.ones_like(w), float(len(w))
    step = total / n
    pointers = rng.random() * step + step * np.arange(n)
    return np.minimum(np.searchsorted(np.cumsum(w), pointers, side="right"), len(w) - 1)


def rank_weights(fitness: np.ndarray, pressure: float) -> np.ndarray:
    """Linear ranking probabilities: the best gets ``pressure`` times the average share, the worst
    ``2 - pressure`` times.

    >>> rank_weights(np.array([0.1, 0.9, 0.5]), 2.0).round(3).tolist()
    [0.0, 0.667, 0.333]
    """
    n = len(fitness)
    if n == 1:
        return np.ones(1)
    ranks = np.empty(n)
    ranks[np.argsort(fitness, kind="stable")] = np.arange(n)
    return (2.0 - pressure) / n + 2.0 * ranks * (pressure - 1.0) / (n * (n - 1))


def select(rng: np.random.Generator, fitness: np.ndarray, n: int, method: str, pressure: float) -> np.ndarray:
    w = fitness if method == "sus" else rank_weights(fitness, pressure)
    return sus(rng, w, n)
