"""The compiled playout (agents.playout) against the generic episode loop: equal to the bit."""

import numpy as np
import pytest

from anytime_learning.agents import playout
from anytime_learning.agents.decision import DecisionMaker
from anytime_learning.agents.defaults import default_strategies, random_strategy
from anytime_learning.agents.settings import DecisionSettings
from anytime_learning.world.effects import (
    AccelerationLimit,
    ActuationDelay,
    Current,
    Drag,
    Extensions,
    LagBySpeed,
    LateralSlip,
    SensorBias,
    SpeedLag,
    SpeedTurnLimit,
    TurnAcceleration,
    TurnRateLimit,
)
from anytime_learning.world.model import KinematicModel
from anytime_learning.world.params import ModelParams, PhysicsParams, TargetSpeed, TaskParams
from anytime_learning.world.physics import PhysicsWorld
from anytime_learning.world.residual_terms import AgentResidual, HeadingTerms, PositionTerms, Residual, SpeedTerms
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import draw_noise


def generic(*args, **kw):
    """The generic loop, step by step, even where the policy has a compiled one: the reference."""
    return rollout(*args, generic=True, **kw)


CALIBRATED = Extensions(speed_lag=SpeedLag(1.0, 0.5), turn_rate_limit=TurnRateLimit(45.0, 60.0))
MODELS = {
    "plain": Extensions(),
    "calibrated": CALIBRATED,
    "every effect": Extensions(
        speed_lag=SpeedLag(2.0, 0.7),
        turn_rate_limit=TurnRateLimit(30.0, 90.0),
        drag=Drag(0.1),
        lateral_slip=LateralSlip(0.4),
        current=Current((40.0, -25.0)),
        sensor_bias=SensorBias(-120.0),
    ),
    "current only": Extensions(current=Current((60.0, 10.0))),
    "actuators": Extensions(
        speed_lag=SpeedLag(0.6, 0.3),
        lateral_slip=LateralSlip(0.1),
        current=Current((15.0, 5.0)),
        acceleration_limit=AccelerationLimit(300.0, 9e4, 250.0, 900.0, 4e5, 150.0),
        turn_acceleration=TurnAcceleration(200.0, 400.0),
        speed_turn_limit=SpeedTurnLimit(20.0, 15.0),
        lag_by_speed=LagBySpeed(0.5, -0.2),
    ),
    "residual": ModelParams(
        extensions=CALIBRATED,
        residual=Residual(
            AgentResidual(
                dx=PositionTerms(const=-12.0, lat=0.3),
                dy=PositionTerms(const=7.0),
                heading=HeadingTerms(v_turn_prev=0.1),
                speed=SpeedTerms(v=-0.05, v_cmd_prev=0.02),
            ),
            AgentResidual(speed=SpeedTerms(v_v=1e-5)),
        ),
    ),
    "lagged residual": ModelParams(  # terms that read 3 steps back for the tracker, 2 for the target
        extensions=CALIBRATED,
        residual=Residual(
            AgentResidual(
                dx=PositionTerms(cmd=-0.2, cmd_prev=0.2),
                heading=HeadingTerms(v_turn=-0.3, v_turn_prev=0.3),
                speed=SpeedTerms(v_cmd=-0.4, v_cmd_prev=0.4),
                lag=3,
            ),
            AgentResidual(speed=SpeedTerms(v_cmd_prev=0.05), lag=2),
        ),
    ),
}


def population(rng: np.random.Generator, n: int = 12) -> list:
    pop = default_strategies() + [random_strategy(rng, int(rng.integers(1, 65))) for _ in range(n)]
    for st in pop:
        st.mean, st.var = rng.random(len(st)), rng.random(len(st)) * 0.05
        st.default = rng.random(len(st)) < 0.2
    return pop


def both(ext: Extensions, bid_bias: float, noise, task: TaskParams, speed: TargetSpeed, pop: list) -> tuple:
    """Generic and compiled runs of the same strategies on the same episodes (group-major)."""
    dm = DecisionMaker(pop, DecisionSettings(bid_bias=bid_bias))
    group = np.repeat(np.arange(len(pop)), noise.n // len(pop))
    out = []
    for run in (generic, rollout):
        model = KinematicModel(ext if isinstance(ext, ModelParams) else ModelParams(extensions=ext))
        rng = np.random.default_rng(5) if np.isfinite(bid_bias) else None
        policy = dm.policy(group, task.steps, rng, record=True)
        out.append((run(model, policy, task, speed, noise), policy, model))
    if np.isfinite(bid_bias):  # the draws of conflict resolution: as many, from the same stream
        assert out[0][1].rng.bit_generator.state == out[1][1].rng.bit_generator.state
    return out


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("bid_bias", [np.inf, 2.0])
def test_compiled_playout_equals_the_generic_loop(name: str, bid_bias: float) -> None:
    rng = np.random.default_rng(1)
    task, speed = TaskParams(), TargetSpeed(300.0, 60.0)
    pop = population(rng)
    noise = draw_noise(np.random.default_rng(2), 40, task.steps).repeat(len(pop))
    (a, pa, ma), (b, pb, mb) = both(MODELS[name], bid_bias, noise, task, speed, pop)
    assert 0.05 < (a.detected_at >= 0).mean() < 0.95  # both the shared target path and flight are exercised
    np.testing.assert_array_equal(a.payoff, b.payoff)
    np.testing.assert_array_equal(a.tracked, b.tracked)
    np.testing.assert_array_equal(a.detected_at, b.detected_at)
    np.testing.assert_array_equal(pa.fired, pb.fired)
    np.testing.assert_array_equal(pa.kind, pb.kind)
    np.testing.assert_array_equal(np.stack(pa.sensed), np.stack(pb.sensed))
    for k in ("pos", "heading", "turn_rate", "speed", "vel"):  # the model is left in the same final state
        np.testing.assert_array_equal(getattr(ma, k), getattr(mb, k), err_msg=k)


def test_compiled_playout_on_a_subset_of_episodes_in_any_order() -> None:
    """Rows that repeat out of order, and rows of a larger draw: what evaluation batches hand in."""
    rng = np.random.default_rng(3)
    task, speed = TaskParams(), TargetSpeed()
    pop = population(rng, 3)
    rows = rng.permutation(np.repeat(np.arange(0, 300, 7), 2))  # 86 rows
    rows = rows[: len(rows) // len(pop) * len(pop)]
    noise = draw_noise(np.random.default_rng(4), 300, task.steps).subset(rows)
    (a, pa, _), (b, pb, _) = both(CALIBRATED, np.inf, noise, task, speed, pop)
    np.testing.assert_array_equal(a.payoff, b.payoff)
    np.testing.assert_array_equal(pa.fired, pb.fired)


@pytest.mark.parametrize("threads", [2, 3])
def test_threads_change_nothing_but_the_time(threads: int) -> None:
    rng = np.random.default_rng(6)
    task, speed = TaskParams(), TargetSpeed()
    pop = population(rng, 20)
    noise = draw_noise(np.random.default_rng(7), 30, task.steps).repeat(len(pop))  # 690 episodes: several chunks
    dm = DecisionMaker(pop, DecisionSettings(bid_bias=2.0))
    group = np.repeat(np.arange(len(pop)), 30)
    runs = []
    for n in (1, threads):
        model = KinematicModel(ModelParams(extensions=CALIBRATED))
        policy = dm.policy(group, task.steps, np.random.default_rng(8), record=True)
        runs.append((rollout(model, policy, task, speed, noise, threads=n), policy, model))
    (a, pa, ma), (b, pb, mb) = runs
    for x, y in ((a.payoff, b.payoff), (a.detected_at, b.detected_at), (pa.fired, pb.fired), (pa.kind, pb.kind),
                 (np.stack(pa.sensed), np.stack(pb.sensed)), (ma.pos, mb.pos), (ma.vel, mb.vel)):  # fmt: skip
        np.testing.assert_array_equal(x, y)


def test_what_the_compiled_loop_cannot_run_goes_to_the_generic_one() -> None:
    policy = DecisionMaker(default_strategies()).policy(np.zeros(5, np.int64), 20)
    model = KinematicModel(ModelParams(extensions=CALIBRATED))
    assert playout.compiled(model)
    assert policy.playout(model, TaskParams(), TargetSpeed(), draw_noise(np.random.default_rng(0), 5, 20), 1) is not None
    assert not playout.compiled(KinematicModel(ModelParams(extensions=Extensions(actuation_delay=ActuationDelay(2)))))
    assert not playout.compiled(PhysicsWorld(PhysicsParams()))
    task, speed = TaskParams(), TargetSpeed()
    noise = draw_noise(np.random.default_rng(0), 5, task.steps)
    delayed = Extensions(actuation_delay=ActuationDelay(2), speed_lag=SpeedLag(1.0, 0.5))
    a = generic(KinematicModel(ModelParams(extensions=delayed)), policy, task, speed, noise).payoff
    b = rollout(KinematicModel(ModelParams(extensions=delayed)), policy, task, speed, noise).payoff
    np.testing.assert_array_equal(a, b)
