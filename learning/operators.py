"""SAMUEL's operators as small functions over rule arrays.

Every operator takes what it needs and a ``numpy.random.Generator`` and returns new objects; none
works in place. Lamarckian operators (SPECIALIZE, GENERALIZE, AVOID, MERGE) make a new rule from
the experience of the last evaluation and keep the old one; DELETE returns the rules to keep.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..agents.rules import HI, LO, SIZES, SPEED, TURN, Strategy
from ..agents.sensors import N_SENSORS, SENSORS, SPEEDS, TURNS_DEG
from ..agents.tables import MATCH_PARTIAL
from ..world.task import jit

CYCLIC = np.array([s.cyclic for s in SENSORS])


@dataclass(frozen=True)
class Experience:
    """One strategy's episodes of the last evaluation."""

    payoff: np.ndarray  # (E,)
    fired: np.ndarray  # (E, T) rule index, -1 = none
    kind: np.ndarray  # (E, T) match kind
    values: np.ndarray  # (E, T, 6) coarse sensor values


# ---------------------------------------------------------------- intervals


def _unwrap(lo: np.ndarray, hi: np.ndarray, v: np.ndarray | None = None):
    """Cyclic intervals as plain ones on a doubled scale (hi >= lo; v moved into range)."""
    hi = np.where(hi < lo, hi + SIZES, hi)
    if v is None:
        return lo, hi
    v = np.where(CYCLIC & (v < lo), v + SIZES, v)
    return lo, hi, v


def _rewrap(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    full = (hi - lo) >= SIZES - 1
    lo, hi = np.where(full, 0, lo % SIZES), np.where(full, SIZES - 1, hi % SIZES)
    return lo, hi


def inside(lo: np.ndarray, hi: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.where(lo <= hi, (lo <= v) & (v <= hi), (v >= lo) | (v <= hi))


def generality(st: Strategy) -> np.ndarray:
    """Per rule, the mean share of each sensor's scale that its condition accepts."""
    lo, hi = _unwrap(st.lo, st.hi)
    return ((hi - lo + 1) / SIZES).mean(axis=1)


def specialize_interval(lo: np.ndarray, hi: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move each end half-way toward the reading (speed [100, 1500] at 500 -> [300, 1000])."""
    lo, hi, v = _unwrap(lo, hi, v)
    return _rewrap(lo + (v - lo) // 2, hi - (hi - v) // 2)


def cover_interval(lo: np.ndarray, hi: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Widen each condition just enough to accept the reading (cyclic: at the nearer end)."""
    ok = inside(lo, hi, v)
    up = (v - hi) % SIZES
    down = (lo - v) % SIZES
    new_lo = np.where(CYCLIC, np.where(down < up, v, lo), np.minimum(lo, v))
    new_hi = np.where(CYCLIC, np.where(down < up, hi, v), np.maximum(hi, v))
    return np.where(ok, lo, new_lo), np.where(ok, hi, new_hi)


def hull_interval(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The smallest plain interval holding both (a wrapping cyclic one becomes "any")."""
    wraps = (lo1 > hi1) | (lo2 > hi2)
    lo, hi = np.minimum(lo1, lo2), np.maximum(hi1, hi2)
    return np.where(wraps, 0, lo), np.where(wraps, SIZES - 1, hi)


def overlaps(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> np.ndarray:
    return inside(lo1, hi1, lo2) | inside(lo1, hi1, hi2) | inside(lo2, hi2, lo1) | inside(lo2, hi2, hi1)


def subsumes(st: Strategy) -> np.ndarray:
    """(R, R) bool: rule i's conditions contain rule j's and both recommend the same action."""
    return _subsumes(st.lo, st.hi, st.turn, st.speed, SIZES, CYCLIC)


@jit
def _subsumes(lo, hi, turn, speed, sizes, cyclic):
    r = lo.shape[0]
    out = np.zeros((r, r), np.bool_)
    for i in range(r):
        for j in range(r):
            if turn[i] != turn[j] or speed[i] != speed[j]:
                continue
            ok = True
            for k in range(lo.shape[1]):
                a_lo, a_hi, b_lo, b_hi = lo[i, k], hi[i, k], lo[j, k], hi[j, k]
                if a_hi < a_lo:
                    a_hi += sizes[k]
                if b_hi < b_lo:
                    b_hi += sizes[k]
                inner = a_lo <= b_lo and b_hi <= a_hi
                if not inner and cyclic[k]:
                    inner = a_lo <= b_lo + sizes[k] and b_hi + sizes[k] <= a_hi
                if not inner:
                    ok = False
                    break
            out[i, j] = ok
    return out


# ---------------------------------------------------------------- rules from experience


def _one(st: Strategy, j: int, lo: np.ndarray, hi: np.ndarray, turn: int | None = None,
         speed: int | None = None, fresh: bool = False) -> Strategy:  # fmt: skip
    r = st.take(np.array([j]))
    r.lo, r.hi = lo[None, :].astype(np.int64), hi[None, :].astype(np.int64)
    if turn is not None:
        r.turn = np.array([turn])
    if speed is not None:
        r.speed = np.array([speed])
    r.age = np.zeros(1, np.int64)
    r.default = np.zeros(1, bool)
    r.activity = np.ones(1)
    if fresh:
        r.mean, r.var = np.array([0.5]), np.zeros(1)
    return r


def _pick(rng: np.random.Generator, mask: np.ndarray) -> tuple[int, int] | None:
    e, t = np.nonzero(mask)
    if len(e) == 0:
        return None
    k = int(rng.integers(len(e)))
    return int(e[k]), int(t[k])


def specialize(st: Strategy, exp: Experience, rng: np.random.Generator, high: float) -> Strategy | None:
    """A general rule that fired in a high-payoff episode, narrowed toward what it saw then."""
    general = generality(st) > 0.5
    ok = (exp.payoff[:, None] >= high) & (exp.fired >= 0)
    ok &= general[np.maximum(exp.fired, 0)]
    hit = _pick(rng, ok)
    if hit is None:
        return None
    e, t = hit
    j = int(exp.fired[e, t])
    lo, hi = specialize_interval(st.lo[j], st.hi[j], exp.values[e, t])
    if np.array_equal(lo, st.lo[j]) and np.array_equal(hi, st.hi[j]):
        return None
    return _one(st, j, lo, hi)


def generalize(st: Strategy, exp: Experience, rng: np.random.Generator) -> Strategy | None:
    """COVER: after a partial match, the fired rule widened to accept the reading."""
    hit = _pick(rng, (exp.kind == MATCH_PARTIAL) & (exp.fired >= 0))
    if hit is None:
        return None
    e, t = hit
    j = int(exp.fired[e, t])
    lo, hi = cover_interval(st.lo[j], st.hi[j], exp.values[e, t])
    return _one(st, j, lo, hi)


def avoid(st: Strategy, exp: Experience, rng: np.random.Generator, low: float) -> Strategy | None:
    """After a low payoff: a rule that fired then, with a different action."""
    hit = _pick(rng, (exp.payoff[:, None] <= low) & (exp.fired >= 0))
    if hit is None:
        return None
    j = int(exp.fired[hit])
    n_act = len(TURNS_DEG) * len(SPEEDS)
    old = int(st.turn[j]) * len(SPEEDS) + int(st.speed[j])
    new = (old + 1 + int(rng.integers(n_act - 1))) % n_act
    return _one(st, j, st.lo[j], st.hi[j], turn=new // len(SPEEDS), speed=new % len(SPEEDS), fresh=True)


def merge(st: Strategy, rng: np.random.Generator, sd_weight: float) -> Strategy | None:
    """Two strong rules with the same action and overlapping conditions, joined."""
    if len(st) < 2:
        return None
    s = st.strength(sd_weight)
    pair = _merge_pairs(st.lo, st.hi, st.turn, st.speed, s >= np.median(s))
    sub = subsumes(st)
    pair &= ~sub & ~sub.T  # nothing new from a rule and its own special case
    hit = _pick(rng, pair)
    if hit is None:
        return None
    i, j = hit
    lo, hi = hull_interval(st.lo[i], st.hi[i], st.lo[j], st.hi[j])
    r = _one(st, i, lo, hi)
    r.mean = np.array([(st.mean[i] + st.mean[j]) / 2])
    r.var = np.array([(st.var[i] + st.var[j]) / 2])
    return r


@jit
def _merge_pairs(lo, hi, turn, speed, strong):
    """(R, R) upper triangle: strong rules with the same action whose conditions all overlap."""
    r = lo.shape[0]
    out = np.zeros((r, r), np.bool_)
    for i in range(r):
        if not strong[i]:
            continue
        for j in range(i + 1, r):
            if not strong[j] or turn[i] != turn[j] or speed[i] != speed[j]:
                continue
            ok = True
            for k in range(lo.shape[1]):
                a, b, c, d = lo[i, k], hi[i, k], lo[j, k], hi[j, k]
                if not (_in(a, b, c) or _in(a, b, d) or _in(c, d, a) or _in(c, d, b)):
                    ok = False
                    break
            out[i, j] = ok
    return out


@jit
def _in(lo, hi, v):
    return (lo <= v <= hi) if lo <= hi else (v >= lo or v <= hi)


def delete(st: Strategy, incubation: int, min_activity: float, min_strength: float, sd_weight: float) -> np.ndarray:
    """Indices of the rules to keep: DELETE drops low-activity, low-strength and subsumed rules
    past their incubation; at least one rule always stays."""
    s = st.strength(sd_weight)
    drop = _delete_mask(st.lo, st.hi, st.turn, st.speed, s, st.age, st.activity, incubation, min_activity,
                        min_strength, SIZES, CYCLIC)  # fmt: skip
    if not drop.any():
        return np.arange(len(st))
    keep = np.nonzero(~drop)[0]
    return keep if len(keep) else np.array([int(np.argmax(s))])


@jit
def _delete_mask(lo, hi, turn, speed, s, age, activity, incubation, min_activity, min_strength, sizes, cyclic):
    r = lo.shape[0]
    drop = np.zeros(r, np.bool_)
    sub = _subsumes(lo, hi, turn, speed, sizes, cyclic)
    for j in range(r):
        if age[j] < incubation:
            continue
        if activity[j] < min_activity or s[j] < min_strength:
            drop[j] = True
            continue
        for i in range(r):  # j is subsumed by a stronger rule (an equal one listed earlier)
            if i != j and sub[i, j] and (s[i] > s[j] or (s[i] == s[j] and i < j)):
                drop[j] = True
                break
    return drop


def cap(st: Strategy, max_rules: int, sd_weight: float) -> Strategy:
    """Keep the strongest ``max_rules`` rules (rules in incubation first)."""
    if len(st) <= max_rules:
        return st
    return st.take(strongest_rules(st.strength(sd_weight), st.age < 1, max_rules))


@jit
def strongest_rules(s, young, m):
    """The ``m`` rules to keep, in their order: young ones first, then by strength, ties by position."""
    order = np.argsort(-s, kind="mergesort")
    ranked = np.empty(order.shape[0], np.int64)
    k = 0
    for first in (True, False):
        for j in order:
            if young[j] == first:
                ranked[k] = j
                k += 1
    return np.sort(ranked[:m])


def dedupe(st: Strategy, sd_weight: float) -> Strategy:
    """Identical rules (same conditions and action) kept once, the strongest (the first of equals)."""
    drop = duplicate_rules(st.lo, st.hi, st.turn, st.speed, st.strength(sd_weight))
    return st.take(np.nonzero(~drop)[0]) if drop.any() else st


@jit
def duplicate_rules(lo, hi, turn, speed, s):
    """Rules that equal a stronger rule, or an equally strong one listed earlier."""
    r = lo.shape[0]
    drop = np.zeros(r, np.bool_)
    for i in range(r):
        for j in range(i + 1, r):
            if turn[i] != turn[j] or speed[i] != speed[j]:
                continue
            same = True
            for k in range(lo.shape[1]):
                if lo[i, k] != lo[j, k] or hi[i, k] != hi[j, k]:
                    same = False
                    break
            if same:
                if s[j] > s[i]:
                    drop[i] = True
                else:
                    drop[j] = True
    return drop


# ---------------------------------------------------------------- genetic operators


def clusters(n_rules: int, exp: Experience | None, high: float) -> np.ndarray:
    """Cluster label per rule: rules that fired one after the other in a high-payoff episode share one."""
    if exp is None:
        return np.arange(n_rules)
    return _clusters(n_rules, exp.fired, exp.payoff >= high)


@jit
def _clusters(n_rules, fired, good):
    parent = np.arange(n_rules)
    for e in range(fired.shape[0]):
        if not good[e]:
            continue
        prev = -1
        for t in range(fired.shape[1]):
            b = fired[e, t]
            if b < 0 or b >= n_rules:
                continue
            if prev >= 0 and prev != b:
                ra, rb = prev, b
                while parent[ra] != ra:
                    ra = parent[ra]
                while parent[rb] != rb:
                    rb = parent[rb]
                parent[ra] = rb
            prev = b
    out = np.empty(n_rules, np.int64)
    for a in range(n_rules):
        r = a
        while parent[r] != r:
            r = parent[r]
        out[a] = r
    return out


def crossover(a: Strategy, b: Strategy, la: np.ndarray, lb: np.ndarray, rng: np.random.Generator) -> tuple[Strategy, Strategy]:
    """Rule-level crossover: whole clusters of rules go to one child or the other."""
    both = Strategy.concat([a, b])
    r1, r2 = cross_rows(rng, np.asarray(la, np.int64), np.asarray(lb, np.int64))
    c1, c2 = both.take(r1), both.take(r2)
    c1.name, c2.name = a.name, b.name
    return c1, c2


@jit
def cross_rows(rng, la, lb):
    """The rows of each child of parents with cluster labels ``la`` and ``lb``, as indices into the
    parents' rules laid end to end (a's, then b's); an empty child is its parent again."""
    first = np.concatenate((_split(rng, la), _split(rng, lb)))
    r1, r2 = np.nonzero(first)[0], np.nonzero(~first)[0]
    if r1.shape[0] == 0:
        r1 = np.arange(la.shape[0])
    if r2.shape[0] == 0:
        r2 = np.arange(la.shape[0], la.shape[0] + lb.shape[0])
    return r1, r2


@jit
def _split(rng, labels):
    """Which rules go to the first child: one fair draw per cluster label (labels are small ints)."""
    n = labels.max() + 1 if labels.shape[0] else 0
    heads = np.empty(n, np.bool_)
    for c in range(n):
        heads[c] = rng.random() < 0.5
    first = np.empty(labels.shape[0], np.bool_)
    for j in range(labels.shape[0]):
        first[j] = heads[labels[j]]
    return first


def mutate(st: Strategy, rng: np.random.Generator, p: float) -> Strategy:
    """MUTATION: each rule with probability ``p`` gets one condition or its action set at random."""
    ints = st.arrays()[0].copy()
    hits = mutate_rows(rng, ints, p, SIZES, CYCLIC, len(TURNS_DEG), len(SPEEDS))
    return _changed(st, ints) if hits else st


def creep(st: Strategy, rng: np.random.Generator, p: float) -> Strategy:
    """CREEP: each rule with probability ``p`` moves one end of one condition by one sensor step."""
    ints = st.arrays()[0].copy()
    hits = creep_rows(rng, ints, p, SIZES, CYCLIC)
    return _changed(st, ints) if hits else st


def _changed(st: Strategy, ints: np.ndarray) -> Strategy:
    _, floats, default = st.arrays()
    return Strategy.from_arrays(ints, floats.copy(), default.copy(), st.name)


@jit
def _hits(rng, n, p):
    """Which of ``n`` rules an operator hits, each with probability ``p`` (all drawn before any change)."""
    hit = np.empty(n, np.bool_)
    for j in range(n):
        hit[j] = rng.random() < p
    return hit


@jit
def _random_interval(rng, size, cyclic):
    if rng.random() < 0.3:
        return 0, size - 1
    x, y = rng.integers(0, size), rng.integers(0, size)
    return (x, y) if cyclic else (min(x, y), max(x, y))


@jit
def mutate_rows(rng, ints, p, sizes, cyclic, n_turns, n_speeds):
    """MUTATION on rule rows (``Strategy.arrays`` layout), in place; returns the number of rules hit."""
    hit = _hits(rng, ints.shape[0], p)
    for j in range(ints.shape[0]):
        if not hit[j]:
            continue
        k = rng.integers(0, N_SENSORS + 2)
        if k < N_SENSORS:
            ints[j, LO + k], ints[j, HI + k] = _random_interval(rng, sizes[k], cyclic[k])
        elif k == N_SENSORS:
            ints[j, TURN] = rng.integers(0, n_turns)
        else:
            ints[j, SPEED] = rng.integers(0, n_speeds)
    return hit.sum()


@jit
def creep_rows(rng, ints, p, sizes, cyclic):
    """CREEP on rule rows, in place; returns the number of rules hit."""
    hit = _hits(rng, ints.shape[0], p)
    for j in range(ints.shape[0]):
        if not hit[j]:
            continue
        k = rng.integers(0, N_SENSORS)
        size = sizes[k]
        d = 1 if rng.random() < 0.5 else -1
        lo, hi = ints[j, LO + k], ints[j, HI + k]
        if rng.random() < 0.5:
            ints[j, LO + k] = (lo + d) % size if cyclic[k] else min(max(lo + d, 0), hi)
        else:
            ints[j, HI + k] = (hi + d) % size if cyclic[k] else max(min(hi + d, size - 1), lo)
    return hit.sum()


# ---------------------------------------------------------------- the registry


@dataclass(frozen=True)
class Operator:
    """An operator as the generation cycle (``learning.toolbox``) and the contract tests call it: ``arity``
    parents, the experience of their last evaluation and their rules' cluster labels (``None``: a label per
    rule) in, a list of strategies out (new rules for a Lamarckian operator, changed copies for the others;
    empty when it finds nothing to do). ``gate`` names the rate in ``OperatorConfig`` that decides each
    application (a per-rule rate such as MUTATION's acts inside ``apply`` instead)."""

    name: str
    kind: str  # "lamarckian", "genetic" or "housekeeping"
    arity: int
    apply: Callable[..., list[Strategy]]  # (parents, experience, rng, config, labels=None)
    gate: str | None = None


def _some(x: Strategy | None) -> list[Strategy]:
    return [] if x is None else [x]


def _arange(st: Strategy) -> np.ndarray:
    return np.arange(len(st))


def _labels(parents: tuple[Strategy, ...], labels: tuple[np.ndarray, ...] | None) -> tuple[np.ndarray, ...]:
    return labels if labels is not None else tuple(np.arange(len(st)) for st in parents)


def _registry(*ops: Operator) -> dict[str, Operator]:
    return {o.name: o for o in ops}


OPERATORS: dict[str, Operator] = _registry(
    # Lamarckian, in the order the generation cycle draws them; each gated by its rate of the same name
    Operator("specialize", "lamarckian", 1, lambda p, e, rng, c, *_: _some(specialize(p[0], e, rng, c.operators.high_payoff)),
             gate="specialize"),
    Operator("generalize", "lamarckian", 1, lambda p, e, rng, c, *_: _some(generalize(p[0], e, rng)), gate="generalize"),
    Operator("avoid", "lamarckian", 1, lambda p, e, rng, c, *_: _some(avoid(p[0], e, rng, c.operators.low_payoff)),
             gate="avoid"),
    Operator("merge", "lamarckian", 1, lambda p, e, rng, c, *_: _some(merge(p[0], rng, c.sd_weight)), gate="merge"),
    Operator("crossover", "genetic", 2, lambda p, e, rng, c, lab=None: list(crossover(p[0], p[1], *_labels(p, lab), rng)),
             gate="crossover"),
    Operator("mutation", "genetic", 1, lambda p, e, rng, c, *_: [mutate(p[0], rng, c.operators.mutation)]),
    Operator("creep", "genetic", 1, lambda p, e, rng, c, *_: [creep(p[0], rng, c.operators.creep)]),
    Operator("delete", "housekeeping", 1, lambda p, e, rng, c, *_: [p[0].take(delete(
        p[0], c.operators.incubation, c.operators.delete_activity, c.operators.delete_strength, c.sd_weight))]),
    Operator("dedupe", "housekeeping", 1, lambda p, e, rng, c, *_: [dedupe(p[0], c.sd_weight)]),
    Operator("cap", "housekeeping", 1, lambda p, e, rng, c, *_: [cap(p[0], c.max_rules, c.sd_weight)]),
)  # fmt: skip
