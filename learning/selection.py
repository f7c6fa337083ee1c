"""Selection: stochastic universal sampling over fitness, or over linear ranks."""

from __future__ import annotations

import numpy as np


def sus(rng: np.random.Generator, weights: np.ndarray, n: int) -> np.ndarray:
    """``n`` indices drawn with one spin of ``n`` evenly spaced pointers (Baker 1987).

    >>> sus(np.random.default_rng(0), np.array([1.0, 0.0, 3.0]), 4).tolist()
    [0, 2, 2, 2]
    """
    if n <= 0:  # every place taken by the elite: nothing to draw
        return np.zeros(0, np.int64)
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


def threshold_weights(fitness: np.ndarray, share: float) -> np.ndarray:
    """Equal chances for the top ``share`` of the population, none for the rest (S97's threshold).

    >>> threshold_weights(np.array([0.1, 0.9, 0.5, 0.7]), 0.5).tolist()
    [0.0, 1.0, 0.0, 1.0]
    """
    k = max(1, int(np.ceil(share * len(fitness))))
    w = np.zeros(len(fitness))
    w[np.argsort(-fitness, kind="stable")[:k]] = 1.0
    return w


def select(rng: np.random.Generator, fitness: np.ndarray, n: int, method: str, pressure: float,
           share: float = 0.25, baseline: float = 0.0) -> np.ndarray:  # fmt: skip
    """``n`` parents by SUS over fitness less ``baseline`` (S97's moving baseline), linear ranks or the threshold."""
    if method == "sus":
        w = np.maximum(fitness - baseline, 0.0)
    elif method == "rank":
        w = rank_weights(fitness, pressure)
    else:
        w = threshold_weights(fitness, share)
    return sus(rng, w, n)
