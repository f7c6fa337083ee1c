"""PPO (Stable-Baselines3) on the same model and the same coarse sensors, as a yardstick for SAMUEL.

PPO trains on the kinematic model only, like SAMUEL. At fixed steps of its training wall time the
greedy policy is scored on the same 1000 evaluation episodes in both worlds that ``anytime
evaluate`` uses, so the curve reads as "physics payoff after so many seconds of learning". The
scoring time is not counted as training time. Needs ``pip install '.[rl]'``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...world.rollout import Policy, rollout
from ...world.task import Readings
from ..config.scenario import Scenario
from ..runtime.build import make_world
from ..runtime.evaluate import episode_noise
from .env import STRAIGHT, TrackingVecEnv, command, observe


@dataclass(frozen=True)
class PeerConfig:
    budget_s: float = 300.0  # training wall time
    num_envs: int = 64
    n_steps: int = 160  # per env and update: 8 episodes
    batch_size: int = 2560
    learning_rate: float = 3e-4
    ent_coef: float = 0.01
    gamma: float = 0.99
    eval_every_s: float = 5.0
    eval_episodes: int = 1000
    torch_threads: int = 1
    world: str = "model"  # where PPO practises: the model, or the physics world itself (the race's ceiling)


class GreedyPolicy(Policy):
    """A trained PPO model as a ``world.rollout.Policy``: coarse sensors in, its most likely action out."""

    def __init__(self, model: Any, steps: int) -> None:
        self.model, self.steps = model, steps

    def reset(self, n: int) -> None:
        self.last_turn = np.full(n, STRAIGHT, np.int64)

    def act(self, readings: Readings) -> tuple[np.ndarray, np.ndarray]:
        action, _ = self.model.predict(observe(readings, self.last_turn, self.steps), deterministic=True)
        turn_i, turn, speed = command(action)
        self.last_turn = turn_i
        return turn, speed


def score(model: Any, scenario: Scenario, worlds: dict, episodes: int, seed: int) -> dict[str, float]:
    """Mean payoff of the greedy policy on ``anytime evaluate``'s episodes, per world."""
    noise = episode_noise(scenario, episodes, seed)
    w = scenario.world
    return {name: float(rollout(m, GreedyPolicy(model, w.task.steps), w.task, w.target, noise).payoff.mean())
            for name, m in worlds.items()}  # fmt: skip


def sb3_env(env: TrackingVecEnv) -> Any:
    """Stable-Baselines3's VecEnv interface over a ``TrackingVecEnv`` (its own API predates Gymnasium's)."""
    from stable_baselines3.common.vec_env import VecEnv

    class _Vec(VecEnv):
        def __init__(self) -> None:
            super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
            self._seed: int | None = None

        def reset(self) -> np.ndarray:
            obs, _ = env.reset(seed=self._seed)
            self._seed = None
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self) -> tuple:
            obs, reward, done, _, info = env.step(self._actions)
            infos: list[dict] = [{} for _ in range(env.num_envs)]
            if done.any():
                for i in range(env.num_envs):
                    infos[i] = {"terminal_observation": info["final_obs"][i], "TimeLimit.truncated": False}
            return obs, reward.astype(np.float32), done, infos

        def seed(self, seed: int | None = None) -> list:
            self._seed = seed
            return [seed] * env.num_envs

        def close(self) -> None:
            env.close()

        def get_attr(self, name: str, indices: Any = None) -> list:
            return [getattr(env, name)] * env.num_envs

        def set_attr(self, name: str, value: Any, indices: Any = None) -> None:
            setattr(env, name, value)

        def env_method(self, name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
            return [getattr(env, name)(*args, **kwargs)]

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list:
            return [False] * env.num_envs

    return _Vec()


def make(scenario: Scenario, config: PeerConfig, seed: int) -> Any:
    """An untrained PPO on the vector env of ``config.world``."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(seed)
    return PPO("MlpPolicy", _venv(scenario, config, seed), n_steps=config.n_steps, batch_size=config.batch_size,
               learning_rate=config.learning_rate,
               ent_coef=config.ent_coef, gamma=config.gamma, seed=seed, verbose=0, device="cpu")  # fmt: skip


def retarget(model: Any, scenario: Scenario, config: PeerConfig, seed: int) -> None:
    """Fine-tuning after a change: the same policy, now stepping the changed model."""
    model.set_env(_venv(scenario, config, seed))


def _venv(scenario: Scenario, config: PeerConfig, seed: int) -> Any:
    venv = sb3_env(TrackingVecEnv(scenario, config.world, config.num_envs))
    venv.seed(seed)
    return venv


def phase(model: Any, scenario: Scenario, config: PeerConfig, budget_s: float, seed: int,
          report: Callable[[dict], None] | None = None, start_s: float = 0.0) -> list[dict]:  # fmt: skip
    """PPO until ``budget_s`` seconds of training; the curve of both worlds' scores against training time.

    ``start_s`` (seconds already spent, e.g. on calibrating the model it trains on) counts towards the
    budget, as it does for SAMUEL."""
    from stable_baselines3.common.callbacks import BaseCallback

    worlds = {"model": make_world(scenario, "model"), "physics": make_world(scenario, "physics")}
    curve: list[dict] = []
    start = model.num_timesteps

    class Clock(BaseCallback):
        """Stops at the budget and scores at fixed steps of training time (scoring not counted)."""

        def _on_training_start(self) -> None:
            self.trained, self.t0, self.next_eval = start_s, time.perf_counter(), start_s

        def _on_step(self) -> bool:
            now = time.perf_counter()
            self.trained += now - self.t0
            self.t0 = now
            if self.trained >= self.next_eval or self.trained >= budget_s:
                s = score(model, scenario, worlds, config.eval_episodes, seed)
                row = {"train_s": self.trained, "timesteps": int(self.num_timesteps - start), **s}
                curve.append(row)
                if report:
                    report(row)
                self.next_eval += config.eval_every_s
                self.t0 = time.perf_counter()
            return self.trained < budget_s

    model.learn(total_timesteps=10**12, callback=Clock(), reset_num_timesteps=False)
    return curve
