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
    other = toolbox(_config(("crossover", "creep", "mutation", "cap")))  # CREEP before MUTATION, no dedupe
    assert not other.fused and [o.name for o in other.offspring] == ["crossover", "creep", "mutation", "cap"]
    kids, _, dropped = paper.breed(pop, labels, parents, 20, np.random.default_rng(1))
    others, _, capped = other.breed(pop, labels, parents, 20, np.random.default_rng(1))
    assert max(len(s) for s in kids + others) <= 24  # the cap holds max_rules on both
    assert 0 < capped < dropped  # without dedupe, only the cap drops rules
    assert any(len(a) != len(b) or not np.array_equal(a.lo, b.lo) for a, b in zip(kids, others, strict=True))
    copies = toolbox(_config(("mutation",)))  # no crossover: the parents are copied, then mutated
    kids, crossed, dropped = copies.breed(pop, labels, parents, 20, np.random.default_rng(1))
    assert crossed == 0 and dropped == 0 and [len(s) for s in kids] == [len(pop[i]) for i in parents]


def test_a_learner_runs_on_a_configured_order_read_from_yaml_and_can_be_pickled(tmp_path) -> None:
    import pickle

    from anytime_learning.experiments.config.scenario import load

    f = tmp_path / "s.yaml"
    f.write_text("extends: normal\nlearning:\n  operators: {offspring: [crossover, mutation, cap], lamarckian: true,"
                 " clustering: true}\n")  # fmt: skip
    sc = load(f)
    assert sc.learning.operators.offspring == ("crossover", "mutation", "cap")
    learner = new_learner(sc, 3)
    for _ in range(5):
        learner.step()
        assert max(len(s) for s in learner.state.population) <= sc.learning.max_rules
    ops = learner.state.history[-1]["operators"]
    assert learner.generation == 5 and ops.get("crossover", 0) > 0
    again = pickle.loads(pickle.dumps(learner))  # a learner holds settings and state, no functions
    assert again.generation == 5 and again.state.history == learner.state.history


def test_an_order_that_puts_crossover_after_a_child_operator_is_refused() -> None:
    with pytest.raises(
        ConfigError,
        match=r"^s.yaml: operators: offspring \[.mutation., .crossover.\]: crossover pairs the parents, so it comes first, and",
    ):
        build(OperatorConfig, {"offspring": ["mutation", "crossover"]}, "s.yaml", "operators")
    with pytest.raises(ConfigError, match=r"operators.offspring\[1\]: 'shuffle' is not allowed; allowed: crossover"):
        build(OperatorConfig, {"offspring": ["crossover", "shuffle"]}, "s.yaml", "operators")
    with pytest.raises(ConfigError, match=r"offspring \['crossover', 'crossover', 'cap'\]: .* comes first, and once$"):
        build(OperatorConfig, {"offspring": ["crossover", "crossover", "cap"]}, "s.yaml", "operators")
    with pytest.raises(ConfigError, match=r"offspring \['crossover', 'mutation'\]: .* list cap after it so that none "):
        build(OperatorConfig, {"offspring": ["crossover", "mutation"]}, "s.yaml", "operators")


def test_the_lamarckian_operators_are_chosen_by_name(normal) -> None:
    from anytime_learning.learning.config import LAMARCKIAN
    from anytime_learning.learning.operators import OPERATORS

    assert LAMARCKIAN == tuple(o.name for o in OPERATORS.values() if o.kind == "lamarckian")  # the default: all, in order
    made = {}
    for names in (LAMARCKIAN, ("merge", "avoid")):
        ops = dataclasses.replace(normal.learning.operators, lamarckian=True, lamarckian_operators=names)
        lc = dataclasses.replace(normal.learning, operators=ops, population=10, episodes=5)
        learner = new_learner(dataclasses.replace(normal, learning=lc), 1)
        assert [o.name for o in toolbox(lc).lamarckian] == list(names)
        for _ in range(6):
            learner.step()
        made[names] = {k for h in learner.state.history for k, v in h["operators"].items() if k in LAMARCKIAN and v}
    assert made[("merge", "avoid")] <= {"merge", "avoid"} and made[("merge", "avoid")]
    assert made[LAMARCKIAN] - {"merge", "avoid"}  # with all four, the others make rules too
    with pytest.raises(ConfigError, match=r"lamarckian_operators \['merge', 'merge'\]: list each at most once"):
        build(OperatorConfig, {"lamarckian_operators": ["merge", "merge"]}, "s.yaml", "operators")
