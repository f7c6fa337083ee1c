"""SAMUEL's operators, each on a small hand-made case."""

import numpy as np

from anytime_learning.agents.rules import SIZES, Strategy
from anytime_learning.agents.tables import MATCH_FULL, MATCH_PARTIAL
from anytime_learning.learning import operators as op
from anytime_learning.learning.selection import rank_weights, sus
from anytime_learning.learning.strength import profit_share

ANY_LO, ANY_HI = np.zeros(6, np.int64), SIZES - 1


def rules(*specs) -> Strategy:
    """specs: (conditions dict {sensor index: (lo, hi)}, turn, speed, mean)."""
    lo = np.tile(ANY_LO, (len(specs), 1))
    hi = np.tile(ANY_HI, (len(specs), 1))
    for j, (cond, *_rest) in enumerate(specs):
        for k, (a, b) in cond.items():
            lo[j, k], hi[j, k] = a, b
    return Strategy(lo, hi, [s[1] for s in specs], [s[2] for s in specs], mean=[s[3] for s in specs])


def exp_of(payoff, fired, kind, values) -> op.Experience:
    return op.Experience(np.array(payoff, float), np.array(fired), np.array(kind), np.array(values))


def test_specialize_moves_ends_half_way_toward_the_reading() -> None:
    lo, hi = op.specialize_interval(np.array([0, 0, 0, 0, 2, 0]), np.array([19, 6, 7, 7, 20, 12]), np.array([10, 3, 0, 4, 10, 4]))
    assert lo[4] == 6 and hi[4] == 15  # speed [100, 1000] at 500 -> [300, 750]
    assert lo[5] == 2 and hi[5] == 8
    st = rules(({}, 3, 2, 0.5))
    values = np.zeros((1, 2, 6), np.int64)
    values[0, :, 5] = 4
    new = op.specialize(st, exp_of([1.0], [[0, 0]], [[MATCH_FULL] * 2], values), np.random.default_rng(0), 0.9)
    assert new is not None and (new.lo[0, 5], new.hi[0, 5]) == (2, 8) and new.turn[0] == 3 and len(st) == 1


def test_generalize_covers_the_reading_after_a_partial_match() -> None:
    st = rules(({5: (0, 3), 2: (0, 1)}, 3, 2, 0.5))
    values = np.zeros((1, 1, 6), np.int64)
    values[0, 0, 5], values[0, 0, 2] = 7, 7  # range too far, bearing just clockwise of the interval
    new = op.generalize(st, exp_of([0.5], [[0]], [[MATCH_PARTIAL]], values), np.random.default_rng(0))
    assert (new.lo[0, 5], new.hi[0, 5]) == (0, 7)
    assert (new.lo[0, 2], new.hi[0, 2]) == (7, 1)  # cyclic: widened at the nearer end, wrapping
    assert op.inside(new.lo[0], new.hi[0], values[0, 0]).all()


def test_avoid_changes_the_action_of_a_rule_from_a_bad_episode() -> None:
    st = rules(({5: (0, 3)}, 3, 2, 0.9))
    new = op.avoid(st, exp_of([0.1], [[0]], [[MATCH_FULL]], np.zeros((1, 1, 6), np.int64)), np.random.default_rng(1), 0.3)
    assert (new.turn[0], new.speed[0]) != (3, 2)
    np.testing.assert_array_equal(new.lo, st.lo)


def test_merge_joins_two_strong_rules_with_one_action() -> None:
    st = rules(({5: (0, 3)}, 3, 2, 0.9), ({5: (2, 6)}, 3, 2, 0.8), ({5: (0, 12)}, 1, 1, 0.1))
    new = op.merge(st, np.random.default_rng(0), 0.1)
    assert (new.lo[0, 5], new.hi[0, 5]) == (0, 6) and new.turn[0] == 3


def test_delete_drops_subsumed_weak_and_idle_rules_after_incubation() -> None:
    st = rules(({5: (0, 6)}, 3, 2, 0.9), ({5: (2, 4)}, 3, 2, 0.5), ({5: (8, 9)}, 1, 1, 0.05), ({5: (10, 11)}, 1, 2, 0.6))
    st.activity[:] = [1.0, 1.0, 1.0, 0.01]
    st.age[:] = 10
    assert op.delete(st, 5, 0.1, 0.15, 0.1).tolist() == [0]
    st.age[:] = 2  # still incubating: nothing goes
    assert op.delete(st, 5, 0.1, 0.15, 0.1).tolist() == [0, 1, 2, 3]


def test_crossover_keeps_clusters_together() -> None:
    a = rules(*[({5: (k, k)}, 3, 2, 0.5) for k in range(6)])
    b = rules(*[({5: (k, k)}, 0, 0, 0.5) for k in range(6)])
    exp = exp_of([1.0], [[0, 1, 2, 2, -1]], [[MATCH_FULL] * 5], np.zeros((1, 5, 6), np.int64))
    la = op.clusters(6, exp, 0.9)
    assert la[0] == la[1] == la[2] and len(set(la[3:])) == 3
    for seed in range(20):
        c1, c2 = op.crossover(a, b, la, np.arange(6), np.random.default_rng(seed))
        for c in (c1, c2):
            mine = set(c.lo[c.turn == 3, 5].tolist())
            assert {0, 1, 2} <= mine or not ({0, 1, 2} & mine)
        assert len(c1) + len(c2) == 12 or 6 in (len(c1), len(c2))  # an empty child is a parent's copy


def test_mutation_and_creep_change_rules_without_touching_the_parent() -> None:
    st = rules(*[({5: (3, 6)}, 3, 2, 0.5) for _ in range(50)])
    m = op.mutate(st, np.random.default_rng(0), 1.0)
    assert (st.lo[:, 5] == 3).all()
    assert np.any((m.lo != st.lo) | (m.hi != st.hi)) or np.any((m.turn != st.turn) | (m.speed != st.speed))
    st = rules(*[({5: (3, 6), 2: (1, 3), 0: (0, 19)}, 3, 2, 0.5) for _ in range(200)])
    c = op.creep(st, np.random.default_rng(0), 1.0)
    moved = 0
    for j in range(len(st)):  # exactly one end of one condition, one sensor step (cyclic ends wrap; plain ones clamp)
        d = [(k, end) for k in range(6) for end, a in (("lo", c.lo), ("hi", c.hi)) if a[j, k] != getattr(st, end)[j, k]]
        assert len(d) <= 1, d
        if d:
            (k, end), size = d[0], SIZES[d[0][0]]
            step = (getattr(c, end)[j, k] - getattr(st, end)[j, k]) % size
            assert step in (1, size - 1) and (c.lo[j, k] <= c.hi[j, k] or k in (2, 3))
            moved += 1
    assert moved >= 150  # the rest hit a clamped end (time 0..19, or the interval would invert)


def test_profit_sharing_golden_values() -> None:
    st = rules(({}, 3, 2, 0.5), ({}, 1, 1, 0.5))
    fired = np.array([[0, 0, 1], [0, -1, -1]])
    profit_share([st], fired, np.array([1.0, 0.0]), 2, 0.1, 0.5)
    m0 = 0.9 * (0.9 * 0.5 + 0.1 * 1.0) + 0.1 * 0.0  # rule 0 fired in both episodes (once each)
    m1 = 0.9 * 0.5 + 0.1 * 1.0
    np.testing.assert_allclose(st.mean, [m0, m1])
    v1 = 0.1 * (m1 - 1.0) ** 2
    np.testing.assert_allclose(st.var[1], v1)
    np.testing.assert_allclose(st.activity, [0.5 + 0.5 * 1.0, 0.5 + 0.5 * 0.5])


def test_selection() -> None:
    idx = sus(np.random.default_rng(0), np.array([0.0, 1.0, 3.0]), 400)
    assert abs((idx == 2).mean() - 0.75) < 0.01 and not (idx == 0).any()
    np.testing.assert_allclose(rank_weights(np.array([0.3, 0.1, 0.2]), 1.6).sum(), 1.0)
