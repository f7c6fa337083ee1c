"""Robust learning: the model's ensemble (world.ensemble) in both episode loops, and in the learner."""

import dataclasses

import numpy as np
import pytest

from anytime_learning.agents.decision import DecisionMaker
from anytime_learning.agents.settings import DecisionSettings
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.config.schema import ConfigError
from anytime_learning.learning.config import LearnerConfig, RobustConfig
from anytime_learning.learning.samuel import Learner
from anytime_learning.world.effects import (
    AccelerationLimit,
    ActuationDelay,
    Extensions,
    LateralSlip,
    SpeedLag,
    SpeedTurnLimit,
    TurnRateLimit,
)
from anytime_learning.world.ensemble import members, perturb
from anytime_learning.world.model import M_ACCEL, KinematicModel
from anytime_learning.world.params import ModelParams, TargetSpeed, TaskParams
from anytime_learning.world.residual_terms import AgentResidual, HeadingTerms, PositionTerms, Residual, SpeedTerms
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import draw_noise
from tests.test_playout import population

BOATLIKE = ModelParams(Extensions(
    speed_lag=SpeedLag(0.7, 0.3), lateral_slip=LateralSlip(0.1), speed_turn_limit=SpeedTurnLimit(20.0, 15.0),
    acceleration_limit=AccelerationLimit(300.0, 9e4, 250.0, 1e4, 4e5, 150.0),
))  # fmt: skip


def test_members_perturb_what_is_there_and_nothing_else() -> None:
    ms = members(BOATLIKE, 5, 0.3)
    assert ms[0] == BOATLIKE and ms == members(BOATLIKE, 5, 0.3)  # the model first; the same model, the same members
    assert len(set(ms)) == 5
    for m in ms[1:]:
        e = m.extensions
        assert e.acceleration_limit.target == 1e4  # no bound stays no bound
        assert e.drag is None and e.current is None and e.turn_rate_limit is None  # absent stays absent
        assert 0.0 < e.lateral_slip.slip <= 0.99 and e.speed_lag.tracker > 0.0
    lags = np.array([m.extensions.speed_lag.tracker for m in members(BOATLIKE, 64, 0.3)[1:]])
    assert abs(np.std(np.log(lags / 0.7)) - 0.3) < 0.1  # the spread is the log's sd
    assert members(BOATLIKE, 3, 0.0)[1] == BOATLIKE
    with pytest.raises(ValueError):
        members(BOATLIKE, 0, 0.1)


def test_a_member_perturbs_the_residual_terms_and_keeps_its_constants() -> None:
    res = Residual(AgentResidual(dx=PositionTerms(const=-20.0, lat=0.4), heading=HeadingTerms(v_turn_prev=0.15)),
                   AgentResidual(speed=SpeedTerms(v=-0.1)), range_reading=-50.0)  # fmt: skip
    ms = members(dataclasses.replace(BOATLIKE, residual=res), 4, 0.3)
    for m in ms[1:]:
        r = m.residual
        assert r.tracker.dx.const == -20.0 and r.range_reading == -50.0  # a drift and an offset: shared by all
        assert r.tracker.dx.lat != 0.4 and r.tracker.heading.v_turn_prev != 0.15 and r.target.speed.v != -0.1
        assert r.tracker.dx.cmd == 0.0 and r.tracker.dy is None  # absent terms stay absent
    KinematicModel.over(ms)  # and the members share their drift


def test_a_member_keeps_a_parameter_within_its_range() -> None:
    m = ModelParams(Extensions(lateral_slip=LateralSlip(0.98), turn_rate_limit=TurnRateLimit(170.0, 2.0)))
    for _ in range(20):
        e = perturb(m, 2.0, np.random.default_rng(_)).extensions
        assert 0.0 <= e.lateral_slip.slip <= 0.99 and 1.0 <= e.turn_rate_limit.target_deg <= 180.0


def test_a_bound_near_its_top_stays_a_bound() -> None:
    """At the top of its range a bound is no bound: a member drawn above it is held just below, so it keeps the effect."""
    m = ModelParams(Extensions(acceleration_limit=AccelerationLimit(9000.0, 9e6, 9000.0, 1e4, 1e7, 1e4)))
    for k in range(30):
        e = perturb(m, 1.0, np.random.default_rng(k)).extensions.acceleration_limit
        assert e.tracker < 1e4 and e.tracker_power < 1e7 and e.tracker_brake < 1e4
        assert e.target == 1e4 and e.target_power == 1e7  # and no bound stays no bound
    assert KinematicModel(perturb(m, 3.0, np.random.default_rng(0))).tables[0, 0, M_ACCEL] < np.inf


def play(model: KinematicModel, loop, noise, pop, task, speed):
    dm = DecisionMaker(pop, DecisionSettings())
    policy = dm.policy(np.repeat(np.arange(len(pop)), noise.n // len(pop)), task.steps, None, record=True)
    return loop(model, policy, task, speed, noise), policy


@pytest.mark.parametrize("loop", [lambda *a: rollout(*a, generic=True), rollout], ids=["generic", "compiled"])
def test_an_episode_moves_as_the_member_its_row_names(loop) -> None:
    """The ensemble's payoff on episode row r is member r % k's payoff alone, in both loops; every strategy
    that plays row r meets the same member."""
    rng = np.random.default_rng(11)
    task, speed = TaskParams(), TargetSpeed(300.0, 60.0)
    pop = population(rng, 5)
    n, k = 24, 3
    ms = members(BOATLIKE, k, 0.4)
    noise = draw_noise(np.random.default_rng(12), n, task.steps).repeat(len(pop))
    whole, _ = play(KinematicModel.over(ms), loop, noise, pop, task, speed)
    pay = whole.payoff.reshape(len(pop), n)
    for j, m in enumerate(ms):
        rows = np.arange(n)[np.arange(n) % k == j]
        sub = draw_noise(np.random.default_rng(12), n, task.steps).subset(rows).repeat(len(pop))
        alone, _ = play(KinematicModel(m), loop, sub, pop, task, speed)
        np.testing.assert_array_equal(pay[:, rows], alone.payoff.reshape(len(pop), len(rows)))
    single, _ = play(KinematicModel(BOATLIKE), loop, noise, pop, task, speed)
    assert not np.array_equal(single.payoff, whole.payoff)  # the members do move differently


def test_one_member_is_the_model_to_the_bit() -> None:
    rng = np.random.default_rng(13)
    task, speed = TaskParams(), TargetSpeed()
    pop = population(rng, 4)
    noise = draw_noise(np.random.default_rng(14), 30, task.steps).repeat(len(pop))
    a, pa = play(KinematicModel(BOATLIKE), rollout, noise, pop, task, speed)
    b, pb = play(KinematicModel.over([BOATLIKE]), rollout, noise, pop, task, speed)
    np.testing.assert_array_equal(a.payoff, b.payoff)
    np.testing.assert_array_equal(pa.fired, pb.fired)


def test_members_must_share_what_the_loop_and_sensors_read() -> None:
    other = dataclasses.replace(BOATLIKE, extensions=dataclasses.replace(BOATLIKE.extensions, actuation_delay=ActuationDelay(2)))
    with pytest.raises(ValueError, match="share"):
        KinematicModel.over([BOATLIKE, other])


def test_the_learner_plays_the_ensemble_and_stays_reproducible() -> None:
    task, target = TaskParams(), TargetSpeed()
    cfg = dataclasses.replace(LearnerConfig(population=10, episodes=8), robust=RobustConfig(4, 0.3))

    def run(c: LearnerConfig) -> list:
        learner = Learner(c, task, target, BOATLIKE, np.random.default_rng(3))
        return [learner.step()["best"] for _ in range(3)]

    assert run(cfg) == run(cfg)
    assert run(cfg) != run(dataclasses.replace(cfg, robust=RobustConfig()))
    learner = Learner(cfg, task, target, BOATLIKE, np.random.default_rng(3))
    assert learner._world.tables.shape[0] == 4
    learner.restart(target, model=ModelParams(Extensions(speed_lag=SpeedLag(1.0, 0.5))))
    assert learner._world.tables.shape[0] == 4  # a new model gets its own ensemble


def test_a_bad_robust_setting_is_one_line(tmp_path) -> None:
    for bad, key in (("models: 0", "models"), ("spread: -1", "spread"), ("spread: .nan", "spread"),
                     ("models: 21", "at most learning.episodes")):  # fmt: skip
        p = tmp_path / "s.yaml"
        p.write_text(f"extends: normal\nlearning:\n  robust:\n    {bad}\n")
        with pytest.raises(ConfigError, match=key) as e:
            load(p)
        assert "\n" not in str(e.value) and str(p) in str(e.value)
