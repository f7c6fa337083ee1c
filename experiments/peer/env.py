"""The tracking task as Gymnasium environments, for learners other than SAMUEL.

Both environments drive the same ``world.rollout.Episodes`` the rest of the project plays, so an
episode here is an episode there: ``reset(seed=s)`` draws the episodes ``anytime evaluate --seed s``
scores, and a rule strategy played through the environment earns the payoffs ``evaluate`` gives it
(a contract test). The observation is what a rule's conditions see, the six coarse sensors (time,
last turn, bearing, heading, target speed, range) as integers; an action is one of the 7 x 5 turn and
speed commands; the reward is the episode's payoff, paid at its last step (the task pays nothing
before). Episodes last ``task.steps`` steps and end by the task, never by truncation.

>>> from anytime_learning.experiments.config.scenario import load
>>> env = TrackingVecEnv(load("normal"), "model", num_envs=4)
>>> obs, _ = env.reset(seed=0)
>>> obs.shape, int(env.single_action_space.n)
((4, 6), 35)
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ...agents.sensors import SENSORS, SPEEDS, STRAIGHT, TURNS_DEG, discretise
from ...world.rollout import Episodes
from ...world.task import Readings, draw_noise
from ..config.scenario import Scenario
from ..config.schema import short
from ..runtime.build import make_world
from ..runtime.seeding import generator
from . import registration
from .registration import ENV_ID as ENV_ID  # the id, for gymnasium.make(ENV_ID)

TURN_RAD = np.deg2rad(np.array(TURNS_DEG))
SPEED_VALUES = np.array(SPEEDS)
N_ACTIONS = len(TURNS_DEG) * len(SPEEDS)
OBSERVATION = spaces.MultiDiscrete([s.size for s in SENSORS])
ACTION = spaces.Discrete(N_ACTIONS)


def action_of(turn: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """The action index of a turn index and a speed index (turn-major)."""
    return np.asarray(turn, np.int64) * len(SPEEDS) + np.asarray(speed, np.int64)


def command(action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(turn index, turn in radians, speed) of each action."""
    raw = np.asarray(action)
    if raw.dtype == bool or not np.issubdtype(raw.dtype, np.integer):  # 1.5 is no action, nor is "a"
        raise ValueError(f"actions must be whole numbers in 0..{N_ACTIONS - 1}, got {raw.dtype} {short(repr(action))}")
    a = raw.astype(np.int64)
    if a.size and (a.min() < 0 or a.max() >= N_ACTIONS):
        raise ValueError(f"actions must be in 0..{N_ACTIONS - 1}")
    turn = a // len(SPEEDS)
    return turn, TURN_RAD[turn], SPEED_VALUES[a % len(SPEEDS)]


def observe(readings: Readings, last_turn: np.ndarray, steps: int) -> np.ndarray:
    """The coarse sensors, (N, 6), in ``OBSERVATION``'s bounds."""
    return discretise(readings, last_turn, steps).T.astype(np.int64)


class TrackingVecEnv(VectorEnv):
    """``num_envs`` episodes of one world in lock-step. They all end at the same step; the next
    batch starts in that step (``AutoresetMode.SAME_STEP``), and ``infos["final_obs"]`` holds the
    last observation of the batch that ended (the task has no state after its last step)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, scenario: Scenario, world: str = "model", num_envs: int = 1000) -> None:
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        self.scenario, self.world, self.num_envs = scenario, world, num_envs
        self.single_observation_space, self.single_action_space = OBSERVATION, ACTION
        self.observation_space = batch_space(OBSERVATION, num_envs)
        self.action_space = batch_space(ACTION, num_envs)
        self._mover = make_world(scenario, world)
        self._rng = generator(0, "evaluation")
        self.episodes: Episodes | None = None
        self._last_turn = np.full(num_envs, STRAIGHT, np.int64)
        self._obs = np.zeros((num_envs, len(SENSORS)), np.int64)

    def _start(self) -> np.ndarray:
        w = self.scenario.world
        noise = draw_noise(self._rng, self.num_envs, w.task.steps)
        self.episodes = Episodes(self._mover, w.task, w.target, noise)
        self._last_turn = np.full(self.num_envs, STRAIGHT, np.int64)
        self._obs = observe(self.episodes.readings(), self._last_turn, w.task.steps)
        return self._obs

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """With ``seed``, the episodes ``anytime evaluate --seed SEED --episodes NUM_ENVS`` scores
        come first; without it, the next fresh ones."""
        if seed is not None:
            self._rng = generator(int(seed), "evaluation")
        return self._start(), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.episodes is None:
            raise RuntimeError("call reset() before step()")
        ep = self.episodes
        turn_i, turn, speed = command(np.asarray(actions).reshape(self.num_envs))
        ep.step(turn, speed)
        self._last_turn = turn_i
        steps = self.scenario.world.task.steps
        zeros = np.zeros(self.num_envs, bool)
        if not ep.done:
            self._obs = obs = observe(ep.readings(), self._last_turn, steps)
            return obs, np.zeros(self.num_envs), zeros, zeros, {}
        payoff = ep.outcome().payoff.copy()
        final = self._obs  # the task has no state after its last step: the last one it sensed
        obs = self._start()
        done = np.ones(self.num_envs, bool)
        return obs, payoff, done, zeros, {"final_obs": final, "_final_obs": done, "payoff": payoff}

    def close_extras(self, **kwargs: Any) -> None:
        self.episodes = None


class TrackingEnv(gym.Env):
    """One episode at a time (``gymnasium.utils.env_checker.check_env`` and single-env libraries)."""

    metadata: dict = {"render_modes": []}

    def __init__(self, scenario: Scenario, world: str = "model") -> None:
        self._vec = TrackingVecEnv(scenario, world, 1)
        self.observation_space, self.action_space = OBSERVATION, ACTION
        self._over = True  # no episode until reset()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, _ = self._vec.reset(seed=seed)
        self._over = False
        return obs[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._over:  # the vectorised env starts the next batch by itself; one episode waits for reset()
            raise RuntimeError("the episode is over (or not started): call reset() before step()")
        obs, reward, done, trunc, info = self._vec.step(np.reshape(action, (1,)))
        if done[0]:
            self._over = True
            return info["final_obs"][0], float(reward[0]), True, False, {"payoff": float(reward[0])}
        return obs[0], float(reward[0]), False, False, {}


def make_env(world: str = "model", scenario: str = "normal") -> TrackingEnv:
    """``gymnasium.make(ENV_ID, world=..., scenario=...)``: ``scenario`` is a path or a shipped name."""
    from ..config.scenario import load

    if not isinstance(scenario, (str, os.PathLike)):
        raise TypeError(f"scenario: {type(scenario).__name__}; allowed: a shipped scenario's name or a YAML path")
    return TrackingEnv(load(scenario), world)


def make_vec_env(num_envs: int = 1, world: str = "model", scenario: str = "normal", **_: Any) -> TrackingVecEnv:
    """``gymnasium.make_vec(ENV_ID, num_envs, vectorization_mode="vector_entry_point", ...)``: one batch."""
    from ..config.scenario import load

    return TrackingVecEnv(load(scenario), world, num_envs)


def register() -> None:
    """Register ``ENV_ID`` (done when this module or ``anytime_learning`` is imported)."""
    registration.register(gym)


register()
