"""Contract tests of both worlds: determinism, batch-size invariance, agreement in the limit."""

import numpy as np
import pytest

from anytime_learning.agents.defaults import default_strategies, random_strategy
from anytime_learning.experiments.runtime.evaluate import evaluate
from anytime_learning.world.params import BodyParams, IdealPair
from tests.conftest import replace

WORLDS = ["physics", "model"]


@pytest.mark.parametrize("world", WORLDS)
def test_same_seed_same_results_for_any_batch_size(normal, world) -> None:
    strategies = default_strategies()[:2] + [random_strategy(np.random.default_rng(5), 30)]
    a = evaluate(strategies, normal, world, 300, seed=11).payoffs
    b = evaluate(strategies, normal, world, 300, seed=11).payoffs
    small = replace(normal, evaluation=replace(normal.evaluation, batch=137))
    c = evaluate(strategies, small, world, 300, seed=11).payoffs
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    d = evaluate(strategies, normal, world, 300, seed=12).payoffs
    assert not np.array_equal(a, d)


def _unlimited(normal, substeps):
    """The ideal vehicle with actuators that never bind: the plain model's instant response, through forces."""
    big = BodyParams(max_thrust=1e9, max_torque=1e9, speed_time_constant=0.0, max_turn_rate_deg=3600.0)
    phys = replace(normal.world.physics, vehicle="ideal", substeps=substeps, ideal=IdealPair(tracker=big, target=big))
    return replace(normal, world=replace(normal.world, physics=phys))


def test_physics_with_unlimited_actuators_agrees_with_the_model(normal) -> None:
    strategies = default_strategies()
    n = 2000
    model = evaluate(strategies, normal, "model", n, seed=3)
    physics = evaluate(strategies, _unlimited(normal, 40), "physics", n, seed=3)
    built_in = evaluate(strategies, normal, "physics", n, seed=3)
    for (m, se_m), (p, se_p), (b, _) in zip(model.per_strategy(), physics.per_strategy(), built_in.per_strategy(), strict=True):
        se = np.hypot(se_m, se_p)
        assert abs(m - p) < 2 * se, (m, p, se)
        assert abs(m - b) > 2 * se or abs(m - p) < abs(m - b)  # the limits are what separates them


def test_unlimited_physics_converges_to_the_model_trajectories(normal) -> None:
    from anytime_learning.experiments.runtime.build import make_world
    from anytime_learning.world.rollout import rollout
    from anytime_learning.world.task import draw_noise
    from tests.conftest import Constant

    task = replace(normal.world.task, detection_p0=0.0)  # a detection flip would hide the comparison
    noise = draw_noise(np.random.default_rng(0), 50, task.steps)
    policy = Constant(turn=np.deg2rad(20), speed=450)
    ref = rollout(make_world(normal, "model"), policy, task, normal.world.target, noise, trace=True)
    errs = []
    for k in (10, 40):
        world = make_world(_unlimited(normal, k), "physics")
        out = rollout(world, policy, task, normal.world.target, noise, trace=True)
        errs.append(np.abs(out.trace.arrays()["pos"] - ref.trace.arrays()["pos"]).max())
    assert errs[1] < errs[0] / 3  # the gap is discretisation, shrinking with sub-steps
    assert errs[1] < 100.0
