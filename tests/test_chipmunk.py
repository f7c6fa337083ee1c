"""The physics world's direct path into Chipmunk is held to the ``pymunk.batch`` path, to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from anytime_learning.agents.defaults import default_strategies
from anytime_learning.experiments.runtime.build import decision_maker
from anytime_learning.world import chipmunk as CP
from anytime_learning.world.effects import Current, Drag, Effects, LateralSlip
from anytime_learning.world.params import Obstacles, Rock, Shore
from anytime_learning.world.physics import PhysicsWorld
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import draw_noise
from tests.conftest import replace

ROCKS = Obstacles(rocks=(Rock(x=700.0, y=300.0, radius=250.0), Rock(x=-600.0, y=-500.0, radius=300.0)),
                  shores=(Shore(start=(-4000.0, 1600.0), end=(4000.0, 1600.0), radius=200.0),))  # fmt: skip
ALL = Effects(current=Current(velocity=(30.0, -20.0)), drag=Drag(coefficient=0.2), lateral_slip=LateralSlip(slip=0.3))
SWIRL = Effects(current=Current(velocity=(10.0, 5.0), shear=0.05, vortex_speed=120.0, vortex_radius=600.0))
CASES = {  # (vehicle, effects, obstacles)
    "boat": ("boat", Effects(), Obstacles()),
    "boat, current, drag and slip": ("boat", ALL, Obstacles()),
    "boat, shear and vortex, among rocks": ("boat", SWIRL, ROCKS),
    "ideal": ("ideal", Effects(), Obstacles()),
    "ideal, current, drag and slip, among rocks": ("ideal", ALL, ROCKS),
}


def _traces(normal, case: tuple, direct: bool, n: int) -> tuple[PhysicsWorld, dict[str, np.ndarray]]:
    vehicle, effects, obstacles = case
    physics = replace(normal.world.physics, vehicle=vehicle, effects=effects, obstacles=obstacles)
    world = PhysicsWorld(physics, direct=direct)
    dm = decision_maker(normal, default_strategies()[:2])
    noise = draw_noise(np.random.default_rng(3), n, normal.world.task.steps)
    out = rollout(world, dm.policy(np.arange(n) % 2, normal.world.task.steps), normal.world.task,
                  normal.world.target, noise, trace=True)  # fmt: skip
    return world, {**out.trace.arrays(), "payoff": out.payoff}


def test_this_pymunk_has_the_layout_the_direct_path_reads() -> None:
    assert CP.layout() is not None, "the physics world would fall back to pymunk.batch (slower, same results)"


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("n", [1, 37])
def test_direct_and_batch_paths_give_the_same_episodes(normal, case, n) -> None:
    batch_world, batch = _traces(normal, CASES[case], direct=False, n=n)
    direct_world, direct = _traces(normal, CASES[case], direct=True, n=n)
    assert batch_world._direct is None and direct_world._direct is not None
    # the boat's sub-steps read their frames from Chipmunk's transforms (world.chipmunk.rotation_kept), so the
    # batch path, which computes every frame, holds that shortcut too
    assert direct_world._direct[4] == (CASES[case][0] == "boat")
    for key, value in batch.items():
        assert np.array_equal(direct[key], value), key
    assert direct["pos"].std() > 0  # the episodes moved
    if CASES[case][2].any and n > 1:  # the episodes met the rocks: contacts, and a blocked line of sight
        assert direct["occluded"].any()
        assert len(direct_world.space.shapes) > len(CASES[case][2].rocks)
        assert _touched(direct["pos"], CASES[case][2]), "no body touched a rock: the contact path is untested"


def _touched(pos: np.ndarray, obstacles: Obstacles) -> bool:
    """Whether a body was in contact with a rock at some step (``pos`` (T+1, agent, N, 2))."""
    d = [np.hypot(pos[..., 0] - r.x, pos[..., 1] - r.y) - r.radius - obstacles.agent_radius for r in obstacles.rocks]
    return bool((np.stack(d) < 1.0).any())


def test_this_pymunk_keeps_the_rotation_the_boat_reads() -> None:
    assert CP.rotation_kept(), "the boat's sub-steps would compute their frames (slower, same results)"


def test_a_borrowed_array_refuses_a_strided_view() -> None:
    from numba import njit
    from numba.core.errors import TypingError

    from anytime_learning.world.borrowed import borrowed

    first = njit(lambda m: borrowed(m[1])[0])
    m = np.arange(12.0).reshape(3, 4)
    assert first(m) == 4.0
    with pytest.raises(TypingError, match="C-contiguous"):
        first(np.asfortranarray(m))  # its rows are strided: read as contiguous they would be wrong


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
    world, first = _traces(normal, CASES["boat"], direct=True, n=5)
    dm = decision_maker(normal, default_strategies()[:2])
    task = normal.world.task
    for n in (3, 5):
        noise = draw_noise(np.random.default_rng(3), n, task.steps)
        out = rollout(world, dm.policy(np.arange(n) % 2, task.steps), task, normal.world.target, noise)
        assert world._direct is not None
    assert np.array_equal(out.payoff, first["payoff"])
