"""The parts a scenario describes, built one way for every command: worlds, the learner and the
decision maker that plays strategies with the learner's settings."""

from __future__ import annotations

from ...agents.decision import DecisionMaker
from ...agents.rules import Strategy
from ...learning.samuel import Learner
from ...world.model import KinematicModel
from ...world.physics import PhysicsWorld
from ...world.rollout import Mover
from ...world.task import noise_bytes
from ..config.scenario import Scenario
from .files import require_memory
from .seeding import generator

WORLDS = ("physics", "model")


def make_world(scenario: Scenario, world: str) -> Mover:
    if world == "physics":
        return PhysicsWorld(scenario.world.physics)
    if world == "model":
        return KinematicModel(scenario.world.model)
    raise ValueError(f"world: {world!r}; allowed: {', '.join(WORLDS)}")


def decision_maker(scenario: Scenario, strategies: list[Strategy]) -> DecisionMaker:
    """Strategies compiled with the scenario's learner settings (sd weight, conflict resolution, bid bias)."""
    return DecisionMaker(strategies, scenario.learning.decision)


def check_learner_memory(scenario: Scenario) -> None:
    """A one-line error if one generation's episodes do not fit in this machine's memory."""
    lc = scenario.learning
    what = f"learning.population x learning.episodes ({lc.population:,} x {lc.episodes:,} episodes a generation)"
    require_memory(noise_bytes(lc.population * lc.episodes, scenario.world.task.steps), what)


def new_learner(scenario: Scenario, seed: int) -> Learner:
    """A learner, if one generation's episodes fit in this machine's memory."""
    check_learner_memory(scenario)
    w = scenario.world
    return Learner(scenario.learning, w.task, w.target, w.model, generator(seed, "learner"))
