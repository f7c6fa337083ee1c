"""A strategy's rules compiled into tables, and the compiled decision that reads them: match, partial match and
conflict resolution, batched over episodes.

Rules are compiled into per-sensor-value bitmasks: bit ``p`` of ``masks[g, offset[k] + v]`` is
set when rule ``p`` of strategy ``g`` accepts value ``v`` on sensor ``k``. Bits are ordered by
strength, so "the strongest matching rule" is the lowest set bit, and matching an episode is six
table look-ups and a few ANDs. Partial matches (the rules that satisfy the most conditions)
come from a bit-sliced counter over the same six masks. :func:`decide` is the one decision of every loop:
the policy's step (``agents.decision``) and the compiled playout (``agents.playout``) both call it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..world.task import jit
from .rules import MAX_RULES, SIZES, Strategy
from .sensors import BINS, SPEEDS, STRAIGHT, TURNS_DEG, coarse_one

TURN_RAD = np.deg2rad(np.array(TURNS_DEG))
SPEED_VALUES = np.array(SPEEDS)
N_ACTIONS = len(TURNS_DEG) * len(SPEEDS)
OFFSETS = np.concatenate([[0], np.cumsum(SIZES)[:-1]]).astype(np.int64)
_BITS = np.left_shift(np.uint64(1), np.arange(MAX_RULES, dtype=np.uint64))
MATCH_NONE, MATCH_PARTIAL, MATCH_DEFAULT, MATCH_FULL = -1, 0, 1, 2


class RuleTables(NamedTuple):
    """Compiled strategies. Per strategy ``g``: bit position ``p`` holds rule ``order[g, p]``. A named tuple, so
    the kernels take it as one record."""

    masks: np.ndarray  # (G, sum of sensor sizes) uint64
    valid: np.ndarray  # (G,) uint64: bits of existing rules
    default: np.ndarray  # (G,) uint64: bits of default rules
    turn: np.ndarray  # (G, 65) turn index per bit; slot 64 = nothing to fire
    speed: np.ndarray  # (G, 65) speed index per bit
    strength: np.ndarray  # (G, 64) strength per bit, descending
    order: np.ndarray  # (G, 65) rule index per bit, -1 for none
    by_action: np.ndarray  # (G, actions) uint64: bits of the rules recommending each action

    @property
    def groups(self) -> int:
        return self.valid.shape[0]


class Scales(NamedTuple):
    """The sensors' and the actions' scales the decision reads: each sensor's first column in the masks, the
    turns (rad) and speeds of the actions, the speed's and the range's bins (``agents.sensors.BINS``)."""

    offsets: np.ndarray
    turn_rad: np.ndarray
    speed_values: np.ndarray
    bins: np.ndarray


SCALES = Scales(OFFSETS, TURN_RAD, SPEED_VALUES, BINS)


class Choice(NamedTuple):
    """What the decision writes, per episode: the action (turn in rad, speed), the rule that fired and how it
    matched at each step (``MATCH_*``), and the coarse sensor values it saw (6, N)."""

    turn: np.ndarray
    speed: np.ndarray
    fired: np.ndarray
    kind: np.ndarray
    values: np.ndarray


def compile_strategies(strategies: list[Strategy], sd_weight: float = 0.1, by_strength: bool = True) -> RuleTables:
    """Build the bitmask tables; call again whenever rules or strengths change.

    ``by_strength=False`` ignores strengths: conflicts go to the rule listed first.
    """
    g_n = len(strategies)
    counts = np.array([len(st) for st in strategies], np.int64)
    if counts.max(initial=0) > MAX_RULES:
        big = strategies[int(np.argmax(counts))]
        raise ValueError(f"strategy {big.name!r} has {len(big)} rules; at most {MAX_RULES}")
    group = np.repeat(np.arange(g_n), counts)
    every = Strategy.concat(strategies)
    strength = every.strength(sd_weight)
    if not by_strength:
        strength = np.zeros_like(strength)
    order = np.lexsort((-strength, group))  # by strategy, strongest first, stable
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(len(order)) - starts[group[order]]
    tables = RuleTables(
        masks=np.zeros((g_n, int(SIZES.sum())), np.uint64),
        valid=np.zeros(g_n, np.uint64),
        default=np.zeros(g_n, np.uint64),
        turn=np.full((g_n, MAX_RULES + 1), STRAIGHT, np.int64),
        speed=np.zeros((g_n, MAX_RULES + 1), np.int64),
        strength=np.full((g_n, MAX_RULES), -np.inf),
        order=np.full((g_n, MAX_RULES + 1), -1, np.int64),
        by_action=np.zeros((g_n, N_ACTIONS), np.uint64),
    )
    if len(order):
        local = np.arange(len(order)) - starts[group]  # index of each rule within its strategy
        ranked = every.take(order)  # one gather of the rules' storage, in table order
        rules = Ranked(group[order], pos, local[order], ranked.lo, ranked.hi, ranked.turn, ranked.speed, ranked.default,
                       strength[order])  # fmt: skip
        _fill(rules, SIZES, OFFSETS, len(SPEEDS), tables)
    return tables


class Ranked(NamedTuple):
    """The rules in table order: each one's strategy, bit position and index within its strategy, its conditions,
    action, default flag and strength."""

    group: np.ndarray
    pos: np.ndarray
    local: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    turn: np.ndarray
    speed: np.ndarray
    default: np.ndarray
    strength: np.ndarray


@jit
def _fill(rules, sizes, offsets, n_speeds, tables):
    """The rules (:class:`Ranked`) into the bitmask ``tables`` (:class:`RuleTables`, zeroed)."""
    group, pos, local, lo, hi, turn, speed, deflt, strength = rules
    masks, valid, default, turn_tab, speed_tab, strength_tab, order_tab, by_action = tables
    for r in range(group.shape[0]):
        g, p = group[r], pos[r]
        bit = np.uint64(1) << np.uint64(p)
        for k in range(sizes.shape[0]):
            a, b, o, top = lo[r, k], hi[r, k], offsets[k], sizes[k] - 1
            if a <= b:
                for v in range(max(a, 0), min(b, top) + 1):
                    masks[g, o + v] |= bit
            else:  # a cyclic interval through the end of the scale
                for v in range(0, min(b, top) + 1):
                    masks[g, o + v] |= bit
                for v in range(max(a, 0), top + 1):
                    masks[g, o + v] |= bit
        valid[g] |= bit
        if deflt[r]:
            default[g] |= bit
        turn_tab[g, p] = turn[r]
        speed_tab[g, p] = speed[r]
        strength_tab[g, p] = strength[r]
        order_tab[g, p] = local[r]
        by_action[g, turn[r] * n_speeds + speed[r]] |= bit


@jit
def _lowest_bit(x):
    p = 0
    one = np.uint64(1)
    while (x & one) == 0:
        x >>= one
        p += 1
    return p


@jit
def decide(tb, scales, group, readings, t, t_value, last_turn, bid_bias, u, out):
    """Each episode's action at step ``t``: episode ``i`` plays strategy ``group[i]`` of the tables ``tb``
    (:class:`RuleTables`) on its raw ``readings``, on the :class:`Scales`; into ``out`` (:class:`Choice`)."""
    masks, valid, default, turn_tab, speed_tab, order, strength, by_action = (
        tb.masks, tb.valid, tb.default, tb.turn, tb.speed, tb.order, tb.strength, tb.by_action)  # fmt: skip
    offsets, turn_rad, speed_values, bins = scales.offsets, scales.turn_rad, scales.speed_values, scales.bins
    out_turn, out_speed, fired, kind, values = out.turn, out.speed, out.fired, out.kind, out.values
    zero = np.uint64(0)
    for i in range(group.shape[0]):
        g = group[i]
        v0 = t_value
        v1 = last_turn[i]
        v2, v3, v4, v5 = coarse_one(readings, i, bins)
        values[0, i], values[1, i], values[2, i] = v0, v1, v2
        values[3, i], values[4, i], values[5, i] = v3, v4, v5
        vs = (v0, v1, v2, v3, v4, v5)
        b0 = zero
        b1 = zero
        b2 = zero
        full = ~zero
        for k in range(6):
            m = masks[g, offsets[k] + vs[k]]
            full &= m
            c0 = b0 & m
            b0 ^= m
            c1 = b1 & c0
            b1 ^= c0
            b2 |= c1
        ok = valid[g]
        full &= ok
        sel = full & ~default[g]
        kind[i, t] = MATCH_FULL
        if sel == zero:
            sel = full
            kind[i, t] = MATCH_DEFAULT
        if sel == zero:  # best partial match: most conditions satisfied
            kind[i, t] = MATCH_PARTIAL
            for lv in (b2 & (b1 | b0), b2, b2 | (b1 & b0), b2 | b1, b2 | b1 | b0, ok):
                if lv & ok != zero:
                    sel = lv & ok
                    break
        if sel == zero:
            pos = 64
            kind[i, t] = MATCH_NONE
        elif np.isinf(bid_bias):
            pos = _lowest_bit(sel)
        else:
            total = 0.0
            for a in range(by_action.shape[1]):
                per = sel & by_action[g, a]
                if per != zero:
                    total += max(strength[g, _lowest_bit(per)], 1e-6) ** bid_bias
            draw = u[i] * total
            pos = _lowest_bit(sel)
            acc = 0.0
            for a in range(by_action.shape[1]):
                per = sel & by_action[g, a]
                if per != zero:
                    p = _lowest_bit(per)
                    acc += max(strength[g, p], 1e-6) ** bid_bias
                    if acc > draw:
                        pos = p
                        break
        ti = turn_tab[g, pos]
        out_turn[i] = turn_rad[ti]
        out_speed[i] = speed_values[speed_tab[g, pos]] if pos < 64 else 0.0
        fired[i, t] = order[g, pos]
        last_turn[i] = ti
