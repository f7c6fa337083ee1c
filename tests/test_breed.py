"""The compiled offspring (learning.breed) and the compiled operators against plain references."""

import numpy as np
import pytest

from anytime_learning.agents.defaults import random_strategy
from anytime_learning.agents.rules import SIZES, Strategy
from anytime_learning.agents.sensors import N_SENSORS, SPEEDS, TURNS_DEG
from anytime_learning.learning import operators as op
from anytime_learning.learning.breed import breed

CYCLIC = op.CYCLIC


# ------------------------------------------------------------ plain references: the operators written out in Python


def ref_crossover(a, b, la, lb, rng):
    parts1, parts2 = [], []
    for st, labels in ((a, la), (b, lb)):
        first = (rng.random(int(labels.max(initial=-1)) + 1) < 0.5)[labels]
        parts1.append(st.take(np.nonzero(first)[0]))
        parts2.append(st.take(np.nonzero(~first)[0]))
    c1, c2 = Strategy.concat(parts1, a.name), Strategy.concat(parts2, b.name)
    return (c1 if len(c1) else a.copy()), (c2 if len(c2) else b.copy())


def ref_interval(rng, k):
    size = int(SIZES[k])
    if rng.random() < 0.3:
        return 0, size - 1
    x, y = int(rng.integers(size)), int(rng.integers(size))
    return (x, y) if CYCLIC[k] else (min(x, y), max(x, y))


def ref_mutate(st, rng, p):
    hit = np.nonzero(rng.random(len(st)) < p)[0]
    st = st.copy() if len(hit) else st
    for j in hit:
        k = int(rng.integers(N_SENSORS + 2))
        if k < N_SENSORS:
            st.lo[j, k], st.hi[j, k] = ref_interval(rng, k)
        elif k == N_SENSORS:
            st.turn[j] = rng.integers(len(TURNS_DEG))
        else:
            st.speed[j] = rng.integers(len(SPEEDS))
    return st


def ref_creep(st, rng, p):
    hit = np.nonzero(rng.random(len(st)) < p)[0]
    st = st.copy() if len(hit) else st
    for j in hit:
        k = int(rng.integers(N_SENSORS))
        size = int(SIZES[k])
        d = 1 if rng.random() < 0.5 else -1
        if rng.random() < 0.5:
            v = st.lo[j, k] + d
            st.lo[j, k] = v % size if CYCLIC[k] else min(max(v, 0), st.hi[j, k])
        else:
            v = st.hi[j, k] + d
            st.hi[j, k] = v % size if CYCLIC[k] else max(min(v, size - 1), st.lo[j, k])
    return st


def ref_cap(st, max_rules, sd_weight):
    if len(st) <= max_rules:
        return st
    s = st.mean - sd_weight * np.sqrt(np.maximum(st.var, 0.0))
    order = np.lexsort((-s, ~(st.age < 1)))
    return st.take(np.sort(order[:max_rules]))


def ref_offspring(pop, labels, parents, n_children, rng, p_cross, p_mut, p_creep, sd_weight, max_rules):
    children, crossed, dropped = [], 0, 0
    for k in range(0, len(parents), 2):
        a = parents[k]
        b = parents[k + 1] if k + 1 < len(parents) else parents[0]
        if rng.random() < p_cross:
            pair = ref_crossover(pop[a], pop[b], labels[a], labels[b], rng)
            crossed += 1
        else:
            pair = pop[a].copy(), pop[b].copy()
        children += list(pair)
    out = []
    for ch in children[:n_children]:
        n = len(ch)
        ch = ref_cap(op.dedupe(ref_creep(ref_mutate(ch, rng, p_mut), rng, p_creep), sd_weight), max_rules, sd_weight)
        dropped += n - len(ch)
        out.append(ch)
    return out, crossed, dropped


# ------------------------------------------------------------ checks


def population(rng, n=30):
    pop = []
    for g in range(n):
        st = random_strategy(rng, int(rng.integers(1, 40)), name=f"s{g}")
        if len(st) > 2:  # duplicates for dedupe to find
            st = Strategy.concat([st, st.take(np.array([0, 1]))], st.name)
        if g % 3:  # every third keeps the new rules' statistics: strengths tie, as in a real population
            st.mean, st.var = rng.random(len(st)), rng.random(len(st)) * 0.05
        st.age = rng.integers(0, 3, len(st))
        st.default = rng.random(len(st)) < 0.2
        pop.append(st)
    return pop


def same(a: Strategy, b: Strategy) -> None:
    for x, y in zip(a.arrays(), b.arrays(), strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.name == b.name


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("clustered", [False, True])
def test_compiled_offspring_equal_the_operators_called_one_by_one(seed: int, clustered: bool) -> None:
    rng = np.random.default_rng(seed)
    pop = population(rng)
    labels = [rng.integers(0, max(1, len(s) // 3), len(s)) if clustered else np.arange(len(s)) for s in pop]
    parents = rng.integers(0, len(pop), 27)  # odd: the last pairs with the first
    p_cross, max_rules = (0.8, 24) if seed % 2 else (0.0, 64)
    args = (pop, labels, parents, 26, None, p_cross, 0.3, 0.3, 0.1, max_rules)
    r1, r2 = np.random.default_rng(99 + seed), np.random.default_rng(99 + seed)
    got, crossed, dropped = breed(*args[:4], r1, *args[5:])
    want, crossed_ref, dropped_ref = ref_offspring(*args[:4], r2, *args[5:])
    assert len(got) == len(want) == 26
    for a, b in zip(got, want, strict=True):
        same(a, b)
    assert (crossed, dropped) == (crossed_ref, dropped_ref)
    assert dropped > 0 and (crossed > 0) == (p_cross > 0)  # dedupe (and with max_rules 24, the cap) at work
    assert r1.bit_generator.state == r2.bit_generator.state  # left where the references leave it


def test_each_compiled_operator_equals_its_reference() -> None:
    rng = np.random.default_rng(7)
    pop = population(rng, 12)
    for fn, ref in ((op.mutate, ref_mutate), (op.creep, ref_creep)):
        for st in pop:
            r1, r2 = np.random.default_rng(len(st)), np.random.default_rng(len(st))
            same(fn(st, r1, 0.4), ref(st, r2, 0.4))
            assert r1.bit_generator.state == r2.bit_generator.state
    untouched = pop[0]
    assert op.mutate(untouched, np.random.default_rng(0), 0.0) is untouched  # no hit: the same strategy, no copy
    for st in pop:
        same(op.cap(st, 5, 0.1), ref_cap(st, 5, 0.1))
    for a, b in zip(pop[:-1], pop[1:], strict=False):
        r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
        la, lb = np.arange(len(a)), np.arange(len(b)) % 3
        for x, y in zip(op.crossover(a, b, la, lb, r1), ref_crossover(a, b, la, lb, r2), strict=True):
            same(x, y)
        assert r1.bit_generator.state == r2.bit_generator.state
