"""The bitmask decision maker against a plain reference implementation of SAMUEL's rules."""

import numpy as np

from anytime_learning.agents.decision import RulePolicy
from anytime_learning.agents.defaults import random_strategy
from anytime_learning.agents.rules import SIZES, Strategy
from anytime_learning.agents.tables import compile_strategies
from anytime_learning.world.task import Readings


def reference_choice(st: Strategy, v: np.ndarray, sd_weight: float = 0.1) -> int:
    """Full match (non-default first, then default), else the most conditions met; strongest wins."""
    order = np.argsort(-st.strength(sd_weight), kind="stable")
    inside = st.contains(v[:, None])[:, :, 0]  # (R, 6)
    count = inside.sum(axis=1)
    full = [j for j in order if count[j] == 6 and not st.default[j]]
    if full:
        return int(full[0])
    full = [j for j in order if count[j] == 6]
    if full:
        return int(full[0])
    best = count.max()
    return int(next(j for j in order if count[j] == best))


def readings_for(values: np.ndarray, t: int) -> tuple[Readings, np.ndarray]:
    """Raw readings that discretise exactly to the given coarse values (rows 2..5)."""
    raw = np.empty((4, values.shape[1]))
    raw[0] = values[5] * 250.0 + 100.0
    raw[1] = values[2] * np.pi / 4.0
    raw[2] = values[3] * np.pi / 4.0
    raw[3] = values[4] * 50.0 + 10.0
    return Readings(t, raw), values[1]


def test_bitmask_matching_equals_reference() -> None:
    rng = np.random.default_rng(0)
    strategies = [random_strategy(rng, int(rng.integers(1, 65)), any_p=0.3) for _ in range(40)]
    for st in strategies:
        st.mean = rng.random(len(st))
        st.var = rng.random(len(st)) * 0.05
        st.default = rng.random(len(st)) < 0.2
    tables = compile_strategies(strategies)
    n = 4000
    group = rng.integers(0, len(strategies), n)
    steps = 20
    values = np.stack([rng.integers(0, s, n) for s in SIZES])
    t = 7
    values[0] = t
    readings, last_turn = readings_for(values, t)
    policy = RulePolicy(tables, group, steps, record=True)
    policy.reset(n)
    policy.last_turn = last_turn.copy()
    policy.act(readings)
    np.testing.assert_array_equal(policy.sensed[0], values)
    expected = [reference_choice(strategies[g], values[:, i]) for i, g in enumerate(group)]
    np.testing.assert_array_equal(policy.fired[:, t], expected)


def test_finite_bid_bias_picks_among_competitors_and_infinite_picks_the_strongest() -> None:
    rng = np.random.default_rng(1)
    # Two always-matching rules with different actions and strengths 0.8 and 0.4.
    st = Strategy(np.zeros((2, 6)), np.tile(SIZES - 1, (2, 1)), [0, 6], [1, 2], mean=[0.8, 0.4])
    tables = compile_strategies([st], sd_weight=0.0)
    n = 20000
    readings, _ = readings_for(np.zeros((6, n), np.int64), 0)
    for bias, share in ((np.inf, 1.0), (1.0, 2 / 3), (2.0, 0.8)):
        p = RulePolicy(tables, np.zeros(n, np.int64), 20, bid_bias=bias, rng=rng)
        p.reset(n)
        p.act(readings)
        got = (p.fired[:, 0] == 0).mean()
        assert abs(got - share) < 0.02, (bias, got)
