"""The anytime mechanisms one at a time: the adoption rule, the learning clock, hypothesis
extraction, the monitor's Welch branch, and when restarts happen relative to schedule changes."""

import dataclasses

import numpy as np
import pytest
from scipy import stats

from anytime_learning.agents.defaults import default_strategies, random_strategy
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.loop.anytime import run
from anytime_learning.experiments.loop.clock import LearningClock
from anytime_learning.experiments.loop.execution import ExecutionSystem
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.experiments.studies.lesion import quick
from anytime_learning.learning.samuel import Hypothesis
from anytime_learning.monitor.drift import GaussianMonitor


@pytest.fixture(scope="module")
def table1():
    return load("table1")


def system_with(scenario, strategy):
    learner = new_learner(scenario, 0)
    return ExecutionSystem(scenario, strategy, learner, np.random.default_rng(1), np.random.default_rng(2), None), learner


def test_adoption_takes_a_better_hypothesis_and_refuses_a_worse_one(table1) -> None:
    pursue = default_strategies()[0]
    bad = random_strategy(np.random.default_rng(9), 3)
    system, learner = system_with(table1, bad)
    assert system.consider(Hypothesis(pursue, 0.5, 0), episode=7)
    assert system.current_id == 1 and len(system.strategies) == 2
    a = system.log.adoptions[0]
    assert a.episode == 7 and a.hypothesis > a.current
    # both were scored on the same episodes: replaying those draws gives the same two numbers
    rng = np.random.default_rng(2)
    from anytime_learning.world.task import draw_noise

    pay, _ = learner.play([pursue, bad], draw_noise(rng, table1.anytime.adopt_episodes, table1.world.task.steps))
    assert pay.mean(axis=1).tolist() == [a.hypothesis, a.current]
    assert not system.consider(Hypothesis(bad, 0.9, 1), episode=8)  # worse on the model, whatever it claims
    assert system.current_id == 1 and len(system.log.adoptions) == 1


def test_an_equal_hypothesis_is_not_adopted(table1) -> None:
    pursue = default_strategies()[0]
    system, _ = system_with(table1, pursue)
    assert not system.consider(Hypothesis(pursue.copy(), 1.0, 0), episode=1)


@pytest.mark.parametrize("per_executed,gens", [(100, 30), (50, 15), (200, 60), (0, 0)])
def test_the_learning_clock_sets_the_generations_per_executed_episode(table1, per_executed, gens) -> None:
    sc = quick(table1)
    ac = dataclasses.replace(sc.anytime, episodes=30, schedule=(dataclasses.replace(sc.anytime.schedule[0], last=30),),
                             learning_episodes_per_executed=per_executed, block_eval_episodes=10, record=False)  # fmt: skip
    lc = dataclasses.replace(sc.learning, population=10, episodes=10, hypothesis_episodes=10)  # 100 episodes a generation
    r = run(dataclasses.replace(sc, anytime=ac, learning=lc), "baseline", 0)
    assert r["generations"] == gens


def test_clock_carries_fractions() -> None:
    c = LearningClock(1, 3)
    assert [c.tick() for _ in range(9)] == [0, 0, 1, 0, 0, 1, 0, 0, 1] and c.generations == 3


def test_hypothesis_is_the_best_of_the_top_share_on_fresh_episodes(table1) -> None:
    learner = new_learner(table1, 3)
    for _ in range(5):
        learner.step()
    fit = learner.state.fitness.copy()
    top = set(np.argsort(-fit, kind="stable")[: int(np.ceil(0.2 * len(fit)))].tolist())
    state = learner.rng.bit_generator.state
    h = learner.extract_hypothesis()
    idx = [i for i, s in enumerate(learner.state.population) if np.array_equal(s.lo, h.strategy.lo) and len(s) == len(h.strategy)]
    assert idx and set(idx) & top
    learner.rng.bit_generator.state = state  # re-run the extraction's evaluation: h is its maximum
    pay, _ = learner.evaluate([learner.state.population[i] for i in sorted(top, key=lambda i: (-fit[i], i))], 100)
    assert h.score == pytest.approx(pay.mean(axis=1).max()) and h.generation == 5


def test_after_a_change_the_monitor_tests_with_welch() -> None:
    m = GaussianMonitor(mean=250.0, sd=33.3, window=50, alpha=0.01, test_every=50)
    rng = np.random.default_rng(4)
    fitted = rng.normal(400.0, 10.0, 50)
    for x in fitted:
        m.update(x)
    assert m.change_detected and m.mean == pytest.approx(fitted.mean())
    nxt = rng.normal(402.0, 12.0, 50)
    for x in nxt:
        m.update(x)
    want = stats.ttest_ind(nxt, fitted, equal_var=False).pvalue  # two samples, unequal variances
    assert m.p_mean == pytest.approx(want, rel=1e-9)
    f = nxt.var(ddof=1) / fitted.var(ddof=1)
    assert m.p_var == pytest.approx(2 * min(stats.f.cdf(f, 49, 49), stats.f.sf(f, 49, 49)), rel=1e-9)


def test_restarts_follow_the_schedule_changes(table1) -> None:
    sc = quick(table1)
    sc = dataclasses.replace(sc, anytime=dataclasses.replace(sc.anytime, block_eval_episodes=10, record=False))
    changes = [s.first for s in sc.anytime.schedule[1:]]
    r = run(sc, "anytime", 0)
    eps = [e["episode"] for e in r["restarts"]]
    for c in changes:  # every change is noticed within 15 executed episodes (about 40 speed samples)
        assert any(c <= e <= c + 15 for e in eps), (c, eps)
    assert not any(e < changes[0] for e in eps), eps  # nothing before the first change at alpha 0.01
    assert r["restarts"][0]["mean"] > 300  # the first restart moves the model toward (400, 10)
    assert run(sc, "baseline", 0)["restarts"] == []


def test_episodes_played_ahead_are_those_played_one_at_a_time(table1) -> None:
    """A batch played ahead and cut short by an adoption gives each episode as one-at-a-time play does."""
    from anytime_learning.world.params import TargetSpeed

    env = TargetSpeed(300.0, 40.0)
    seen = {}
    drawn = {}
    for ahead in (1, 4, 7, 11):  # 11: the rest of the batch is all that is left to play
        system, _ = system_with(table1, random_strategy(np.random.default_rng(9), 3))
        drawn[ahead] = system.log.traces
        obs = []
        for k in range(1, 12):
            obs.append(system.execute(k, env, ahead=min(ahead, 12 - k)))
            if k == 5:  # mid-batch for ahead 4 and 7
                assert system.consider(Hypothesis(default_strategies()[0], 0.5, 0), episode=k)
        seen[ahead] = obs
    for ahead in (4, 7, 11):
        for a, b in zip(seen[1], seen[ahead], strict=True):
            assert a.payoff == b.payoff and np.array_equal(a.speeds, b.speeds)
            assert all(np.array_equal(a.trace[k], b.trace[k]) for k in a.trace)
            assert np.array_equal(a.log.noise_u, b.log.noise_u) and np.array_equal(a.log.pos, b.log.pos)
        assert len(drawn[ahead]) == len(drawn[1]) == 11  # the recording's paths: each episode its own
        for (k, a), (j, b) in zip(drawn[1], drawn[ahead], strict=True):
            assert k == j and np.array_equal(a, b)
    assert len({o.payoff for o in seen[1]}) > 3  # the episodes differ from each other
    assert seen[1][5].log.strategy[0] == 1 and seen[1][4].log.strategy[0] == 0


def test_a_block_whose_strategy_already_scored_in_its_segment_keeps_that_score(table1) -> None:
    from types import SimpleNamespace

    from anytime_learning.experiments.loop.anytime import score_blocks

    sc = quick(table1)  # segments of episodes 1-10, 11-50, 51-90, 91-130, 131-140; blocks of 10
    ac = dataclasses.replace(sc.anytime, block_eval_episodes=30)
    system = SimpleNamespace(strategies=default_strategies()[:2])
    blocks = [0, 0, 0, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1]  # block 1 opens segment 2; block 5 opens segment 3
    once, at = score_blocks(dataclasses.replace(sc, anytime=ac), system, blocks, 0)
    every, at_every = score_blocks(dataclasses.replace(sc, anytime=dataclasses.replace(ac, rescore_repeats=True)),
                                   system, blocks, 0)  # fmt: skip
    assert at == [0, 1, 1, 3, 1, 5, 6, 6, 6, 9, 9, 9, 9, 13] and at_every == list(range(14))
    assert [once[a] for a in at] == once  # a repeat has the score of the block it names
    assert all(once[b] == every[b] for b in set(at))  # the blocks that scored: the same episodes either way
    assert once[2] != every[2] and len(set(every)) == len(every)  # a rescore draws fresh episodes
