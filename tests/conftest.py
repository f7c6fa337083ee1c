from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from anytime_learning.experiments.config.scenario import Scenario, load
from anytime_learning.world.rollout import Policy


@pytest.fixture(scope="session")
def normal() -> Scenario:
    return load("normal")


class Constant(Policy):
    """A policy that always commands the same turn and speed (tests poke the worlds with it)."""

    def __init__(self, turn: float = 0.0, speed: float = 300.0) -> None:
        self.turn, self.speed = turn, speed

    def reset(self, n: int) -> None:
        self.n = n

    def act(self, readings):
        return np.full(self.n, self.turn), np.full(self.n, self.speed)


def replace(obj, **kw):
    return dataclasses.replace(obj, **kw)


@pytest.fixture(scope="session")
def ideal() -> Scenario:
    """The normal case on the ideal vehicle: the physics that the calibrated model reproduces exactly."""
    s = load("normal")
    return replace(s, world=replace(s.world, physics=replace(s.world.physics, vehicle="ideal")))


def on_ideal(s: Scenario) -> Scenario:
    """``s`` on the ideal vehicle (see the ``ideal`` fixture)."""
    return replace(s, world=replace(s.world, physics=replace(s.world.physics, vehicle="ideal")))
