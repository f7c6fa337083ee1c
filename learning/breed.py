"""A generation's offspring in one compiled call: crossover, then MUTATION, CREEP, dedupe and the cap.

:func:`breed` does what calling ``operators.crossover`` pair by pair and then ``mutate``, ``creep``,
``dedupe`` and ``cap`` child by child does, with the same kernels, the same draws in the same order
and so the same children (``tests/test_breed.py`` holds the two equal), without a Python call per
operator and per child: the population's rules travel as three arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..agents.rules import AGE, HI, LO, MEAN, SIZES, SPEED, TURN, VAR, Strategy, strength_of
from ..agents.sensors import N_SENSORS, SPEEDS, TURNS_DEG
from ..world.task import jit
from .operators import CYCLIC, creep_rows, cross_rows, duplicate_rules, mutate_rows, strongest_rules


class Rules(NamedTuple):
    """Rules laid end to end in the three stores of ``Strategy.arrays``: ints, floats and the default flags."""

    ints: np.ndarray
    floats: np.ndarray
    default: np.ndarray


class Rates(NamedTuple):
    """The offspring operators' settings: crossover per pair, MUTATION and CREEP per rule, strength's sd weight, the
    cap."""

    crossover: float
    mutation: float
    creep: float
    sd_weight: float
    max_rules: int


class Scale(NamedTuple):
    """Where a rule's values live: each sensor's number of values and whether it is cyclic; the actions' counts."""

    sizes: np.ndarray
    cyclic: np.ndarray
    n_turns: int
    n_speeds: int


def breed(pop: list[Strategy], labels: list[np.ndarray], parents: np.ndarray, n_children: int,
          rng: np.random.Generator, crossover: float, mutation: float, creep: float, sd_weight: float,
          max_rules: int) -> tuple[list[Strategy], int, int]:  # fmt: skip
    """Pairs ``parents[k], parents[k + 1]`` (the last odd one with ``parents[0]``) cross over with
    probability ``crossover`` or are copied; the first ``n_children`` children are then mutated,
    crept, deduplicated and capped. Returns (children, crossovers, rules dropped)."""
    counts = np.array([len(s) for s in pop], np.int64)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    every = Strategy.concat(pop)
    ints, floats, default = every.arrays()
    flat_labels = np.concatenate([np.asarray(lab, np.int64) for lab in labels]) if pop else np.zeros(0, np.int64)
    rates = Rates(crossover, mutation, creep, sd_weight, max_rules)
    scale = Scale(SIZES, CYCLIC, len(TURNS_DEG), len(SPEEDS))
    out, bounds, named, crossed, dropped = _breed(
        rng, Rules(ints, floats, default), start, flat_labels, np.asarray(parents, np.int64), n_children, rates, scale
    )
    out_i, out_f, out_d = out
    children = [
        Strategy.from_arrays(out_i[a:b].copy(), out_f[a:b].copy(), out_d[a:b].copy(), pop[int(g)].name)
        for a, b, g in zip(bounds[:-1], bounds[1:], named, strict=True)
    ]
    return children, int(crossed), int(dropped)


@jit
def _copy_rows(src, rows, dst, at):
    """The ``rows`` of ``src`` into ``dst`` from row ``at`` on (both :class:`Rules`); returns the next free row."""
    for j in rows:
        dst.ints[at] = src.ints[j]
        dst.floats[at] = src.floats[j]
        dst.default[at] = src.default[j]
        at += 1
    return at


@jit
def _breed(rng, pool, start, labels, parents, n_children, rates, scale):
    """The children of ``pool`` (:class:`Rules`; strategy ``g``'s rules at ``start[g]:start[g + 1]``) as one
    :class:`Rules`, with each child's bounds, whose name it carries, the crossovers and the rules dropped."""
    ints, floats = pool.ints, pool.floats
    p_cross, p_mut, p_creep, sd_weight, max_rules = rates
    sizes, cyclic, n_turns, n_speeds = scale
    n_par = parents.shape[0]
    n_pairs = (n_par + 1) // 2
    lens = start[parents + 1] - start[parents]
    room = 2 * (lens.sum() + (lens[0] if n_par else 0))  # a pair's two children hold at most twice its rules
    kid_i = np.empty((room, ints.shape[1]), ints.dtype)
    kid_f = np.empty((room, floats.shape[1]))
    kid_d = np.empty(room, np.bool_)
    kid = Rules(kid_i, kid_f, kid_d)
    kid_at = np.zeros(2 * n_pairs + 1, np.int64)
    named = np.empty(2 * n_pairs, np.int64)  # whose name each child carries
    at, crossed = 0, 0
    for k in range(n_pairs):  # crossover or copies, pair by pair: every crossover draw comes first
        a = parents[2 * k]
        b = parents[2 * k + 1] if 2 * k + 1 < n_par else parents[0]
        ra, rb = np.arange(start[a], start[a + 1]), np.arange(start[b], start[b + 1])
        first, second = ra, rb  # copies
        if rng.random() < p_cross:
            crossed += 1
            r1, r2 = cross_rows(rng, labels[ra], labels[rb])
            pair = np.concatenate((ra, rb))
            first, second = pair[r1], pair[r2]
        at = _copy_rows(pool, first, kid, at)
        kid_at[2 * k + 1] = at
        at = _copy_rows(pool, second, kid, at)
        kid_at[2 * k + 2] = at
        named[2 * k], named[2 * k + 1] = a, b
    n_out = min(n_children, 2 * n_pairs)
    out_i = np.empty((at, ints.shape[1]), ints.dtype)
    out_f = np.empty((at, floats.shape[1]))
    out_d = np.empty(at, np.bool_)
    out = Rules(out_i, out_f, out_d)
    bounds = np.zeros(n_out + 1, np.int64)
    w, dropped = 0, 0
    for c in range(n_out):  # then each child in turn: MUTATION, CREEP, dedupe, the cap
        rows = np.arange(kid_at[c], kid_at[c + 1])
        block = kid_i[kid_at[c] : kid_at[c + 1]]
        mutate_rows(rng, block, p_mut, sizes, cyclic, n_turns, n_speeds)
        creep_rows(rng, block, p_creep, sizes, cyclic)
        s = strength_of(kid_f[rows, MEAN], kid_f[rows, VAR], sd_weight)
        drop = duplicate_rules(block[:, LO : LO + N_SENSORS], block[:, HI : HI + N_SENSORS], block[:, TURN], block[:, SPEED], s)
        keep = rows[~drop]
        if keep.shape[0] > max_rules:
            young = kid_i[keep, AGE] < 1
            keep = keep[strongest_rules(s[~drop], young, max_rules)]
        dropped += rows.shape[0] - keep.shape[0]
        w = _copy_rows(kid, keep, out, w)
        bounds[c + 1] = w
    return Rules(out_i[:w], out_f[:w], out_d[:w]), bounds, named[:n_out], crossed, dropped
