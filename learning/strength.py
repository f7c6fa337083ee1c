"""Rule strength by profit sharing: after every episode, each rule that fired moves its payoff
mean and variance toward the episode's payoff; strength = mean - b * sd."""

from __future__ import annotations

import numpy as np

from ..agents.rules import Strategy
from ..world.task import jit


def profit_share(
    strategies: list[Strategy],
    fired: np.ndarray,
    payoff: np.ndarray,
    episodes: int,
    rate: float,
    activity_rate: float,
) -> None:
    """Update, in place, the strengths of ``strategies`` from their block of ``episodes`` episodes
    each (group-major rows of ``fired`` (rows, T) and ``payoff``), in episode order."""
    counts = np.array([len(s) for s in strategies], np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    every = Strategy.concat(strategies)  # one copy of every rule's statistics, updated and handed back
    _share(fired, payoff, episodes, offsets, counts, rate, activity_rate, every.mean, every.var, every.activity)
    every.scatter_stats(strategies)


@jit
def _share(fired, payoff, episodes, offsets, counts, rate, activity_rate, mean, var, activity):
    stamp = np.full(mean.shape[0], -1, np.int64)
    hits = np.zeros(mean.shape[0])
    for g in range(offsets.shape[0]):
        o = offsets[g]
        for e in range(episodes):
            row = g * episodes + e
            r = payoff[row]
            for t in range(fired.shape[1]):
                j = fired[row, t]
                if j < 0 or stamp[o + j] == row:
                    continue
                stamp[o + j] = row
                hits[o + j] += 1.0
                m = (1.0 - rate) * mean[o + j] + rate * r
                mean[o + j] = m
                var[o + j] = (1.0 - rate) * var[o + j] + rate * (m - r) ** 2
        for j in range(counts[g]):
            activity[o + j] = (1.0 - activity_rate) * activity[o + j] + activity_rate * hits[o + j] / episodes
