"""The toolbox: the operator registry drives the generation, and the compiled offspring are a fast path of it."""

import dataclasses

import numpy as np
import pytest
from test_breed import population, same

from anytime_learning.experiments.config.schema import ConfigError, build
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.learning.config import OFFSPRING, LearnerConfig, OperatorConfig
from anytime_learning.learning.toolbox import toolbox


def _config(offspring: tuple[str, ...] = OFFSPRING, **rates: float) -> LearnerConfig:
    ops = OperatorConfig(offspring=offspring, **{"mutation": 0.3, "creep": 0.3, **rates})
    return LearnerConfig(max_rules=24, operators=ops)


@pytest.mark.parametrize("seed", range(3))
def test_the_registered_operators_called_one_by_one_make_the_compiled_children(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pop = population(rng)
    labels = [rng.integers(0, max(1, len(s) // 3), len(s)) for s in pop]
    parents = rng.integers(0, len(pop), 27)
    tools = toolbox(_config())
    assert tools.fused
    r1, r2 = np.random.default_rng(5 + seed), np.random.default_rng(5 + seed)
    got = tools.breed(pop, labels, parents, 26, r1)
    want = tools._one_by_one(pop, labels, parents, 26, r2)
    assert len(got[0]) == len(want[0]) == 26 and got[1:] == want[1:]
    for a, b in zip(got[0], want[0], strict=True):
        same(a, b)
    assert r1.bit_generator.state == r2.bit_generator.state


def test_another_order_is_built_from_the_registry_and_changes_the_children() -> None:
    rng = np.random.default_rng(2)
    pop = population(rng)
    labels = [np.arange(len(s)) for s in pop]
    parents = rng.integers(0, len(pop), 20)
    paper = toolbox(_config())
    no_cap = toolbox(_config(("crossover", "creep", "mutation", "dedupe")))
    assert not no_cap.fused and [o.name for o in no_cap.offspring] == ["crossover", "creep", "mutation", "dedupe"]
    kids, _, _ = paper.breed(pop, labels, parents, 20, np.random.default_rng(1))
    other, _, _ = no_cap.breed(pop, labels, parents, 20, np.random.default_rng(1))
    assert max(len(s) for s in kids) <= 24 < max(len(s) for s in other)  # without the cap, children keep their size
    copies = toolbox(_config(("mutation",)))  # no crossover: the parents are copied, then mutated
    kids, crossed, dropped = copies.breed(pop, labels, parents, 20, np.random.default_rng(1))
    assert crossed == 0 and dropped == 0 and [len(s) for s in kids] == [len(pop[i]) for i in parents]


def test_a_learner_runs_on_a_configured_order(normal) -> None:
    ops = dataclasses.replace(normal.learning.operators, offspring=("crossover", "mutation", "dedupe"))
    learner = new_learner(dataclasses.replace(normal, learning=dataclasses.replace(normal.learning, operators=ops)), 3)
    for _ in range(5):
        learner.step()
    assert learner.state.generation == 5 and learner.state.history[-1]["operators"].get("crossover", 0) > 0


def test_an_order_that_puts_crossover_after_a_child_operator_is_refused() -> None:
    with pytest.raises(
        ConfigError,
        match=r"s.yaml: operators: offspring \[.mutation., .crossover.\]: crossover pairs the parents, so it can only come first$",
    ):
        build(OperatorConfig, {"offspring": ["mutation", "crossover"]}, "s.yaml", "operators")
    with pytest.raises(ConfigError, match=r"operators.offspring\[1\]: 'shuffle' is not allowed; allowed: crossover"):
        build(OperatorConfig, {"offspring": ["crossover", "shuffle"]}, "s.yaml", "operators")
