import numpy as np
import pytest

from anytime_learning.agents import rules
from anytime_learning.agents.defaults import default_strategies, random_strategy


def test_yaml_round_trip_keeps_rules_and_strengths() -> None:
    st = random_strategy(np.random.default_rng(2), 30)
    st.mean = np.linspace(0.1, 0.9, 30)
    st.var = np.full(30, 0.04)
    st.default[3] = True
    back = rules.from_dict(__import__("yaml").safe_load(rules.dump(st)))
    for k in ("turn", "speed", "default"):
        np.testing.assert_array_equal(getattr(back, k), getattr(st, k))
    np.testing.assert_allclose(back.mean, st.mean, atol=1e-6)
    np.testing.assert_allclose(back.var, st.var, atol=1e-6)
    # intervals meaning "any" may be written differently, but must accept the same values
    v = np.stack([np.random.default_rng(0).integers(0, s, 500) for s in rules.SIZES])
    np.testing.assert_array_equal(back.contains(v), st.contains(v))


def test_defaults_are_readable_yaml() -> None:
    text = rules.dump(default_strategies()[0])
    assert "if:" in text and "then:" in text and "bearing" in text


@pytest.mark.parametrize(
    "data,key",
    [
        ({"rules": []}, "rules"),
        ({"rules": [{"if": {"rng": [0, 250]}, "then": {"turn": 0, "speed": 0}}]}, "rules[0].if.rng"),
        ({"rules": [{"if": {"range": [0, 260]}, "then": {"turn": 0, "speed": 0}}]}, "rules[0].if.range"),
        ({"rules": [{"if": {"range": [500, 250]}, "then": {"turn": 0, "speed": 0}}]}, "rules[0].if.range"),
        ({"rules": [{"then": {"turn": 0, "speed": 10}}]}, "rules[0].then.speed"),
        ({"rules": [{"then": {"turn": 0}}]}, "rules[0].then"),
        ({"rules": [{"then": {"turn": 0, "speed": 0}, "strength": "high"}]}, "rules[0].strength"),
        ({"rules": [{"then": {"turn": 0, "speed": 0}, "weight": 1}]}, "rules[0].weight"),
    ],
)
def test_malformed_strategy_names_the_key(data, key) -> None:
    with pytest.raises(rules.StrategyError) as e:
        rules.from_dict(data, "s.yaml")
    assert str(e.value).startswith(f"s.yaml: {key}:")


def test_cyclic_wrap_is_allowed_on_bearing() -> None:
    st = rules.from_dict({"rules": [{"if": {"bearing": [315, 45]}, "then": {"turn": 0, "speed": 300}}]})
    v = np.zeros((6, 8), np.int64)
    v[2] = np.arange(8)
    assert st.contains(v)[0, 2].tolist() == [True, True, False, False, False, False, False, True]
