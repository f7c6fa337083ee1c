"""The physics world's direct path into Chipmunk is held to the ``pymunk.batch`` path, to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from anytime_learning.agents.defaults import default_strategies
from anytime_learning.experiments.runtime.build import decision_maker
from anytime_learning.world import chipmunk as CP
from anytime_learning.world.effects import Current, Drag, Effects, LateralSlip
from anytime_learning.world.physics import PhysicsWorld
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import draw_noise
from tests.conftest import replace

EFFECTS = {
    "none": Effects(),
    "current, drag and slip": Effects(
        current=Current(velocity=(30.0, -20.0)), drag=Drag(coefficient=0.2), lateral_slip=LateralSlip(slip=0.3)
    ),
}


def _traces(normal, effects: Effects, direct: bool, n: int) -> tuple[PhysicsWorld, dict[str, np.ndarray]]:
    physics = replace(normal.world.physics, effects=effects)
    world = PhysicsWorld(physics, direct=direct)
    dm = decision_maker(normal, default_strategies()[:2])
    noise = draw_noise(np.random.default_rng(3), n, normal.world.task.steps)
    out = rollout(world, dm.policy(np.arange(n) % 2, normal.world.task.steps), normal.world.task,
                  normal.world.target, noise, trace=True)  # fmt: skip
    return world, {**out.trace.arrays(), "payoff": out.payoff}


def test_this_pymunk_has_the_layout_the_direct_path_reads() -> None:
    assert CP.layout() is not None, "the physics world would fall back to pymunk.batch (slower, same results)"


@pytest.mark.parametrize("effects", list(EFFECTS))
@pytest.mark.parametrize("n", [1, 37])
def test_direct_and_batch_paths_give_the_same_episodes(normal, effects, n) -> None:
    batch_world, batch = _traces(normal, EFFECTS[effects], direct=False, n=n)
    direct_world, direct = _traces(normal, EFFECTS[effects], direct=True, n=n)
    assert batch_world._direct is None and direct_world._direct is not None
    for key, value in batch.items():
        assert np.array_equal(direct[key], value), key
    assert direct["pos"].std() > 0  # the episodes moved


def test_a_wrong_offset_is_refused() -> None:
    good = dict(CP.CHIPMUNK7_OFFSETS)
    assert CP.layout_checked(good, step=1) is not None
    for key in good:
        for shift in (-8, 8):
            bad = {**good, key: good[key] + shift}
            assert CP.layout_checked(bad, step=1) is None, (key, shift)
    assert CP.layout_checked({**good, "v": 81}, step=1) is None
    assert CP.layout_checked({k: v for k, v in good.items() if k != "t"}, step=1) is None


def test_reusing_a_world_after_a_batch_of_another_size_stays_on_the_direct_path(normal) -> None:
    world, first = _traces(normal, Effects(), direct=True, n=5)
    dm = decision_maker(normal, default_strategies()[:2])
    task = normal.world.task
    for n in (3, 5):
        noise = draw_noise(np.random.default_rng(3), n, task.steps)
        out = rollout(world, dm.policy(np.arange(n) % 2, task.steps), task, normal.world.target, noise)
        assert world._direct is not None
    assert np.array_equal(out.payoff, first["payoff"])
