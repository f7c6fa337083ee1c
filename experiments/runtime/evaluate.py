"""Score strategies on common episodes, in either world, in batches."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...agents.rules import Strategy
from ...world.rollout import Mover, rollout
from ...world.task import EpisodeNoise, draw_noise, noise_bytes
from ..config.scenario import Scenario
from .build import decision_maker, make_world
from .files import require_memory
from .recording import Recording, episode_blueprint, log_episodes
from .seeding import generator


@dataclass(frozen=True)
class Evaluation:
    payoffs: np.ndarray  # (strategies, episodes)

    @property
    def mean(self) -> float:
        return float(self.payoffs.mean())

    @property
    def stderr(self) -> float:
        p = self.payoffs.ravel()
        return float(p.std(ddof=1) / np.sqrt(len(p))) if len(p) > 1 else 0.0

    def per_strategy(self) -> list[tuple[float, float]]:
        n = self.payoffs.shape[1]
        se = self.payoffs.std(axis=1, ddof=1) / np.sqrt(n) if n > 1 else np.zeros(len(self.payoffs))
        return [(float(m), float(s)) for m, s in zip(self.payoffs.mean(axis=1), se, strict=True)]


def episode_noise(scenario: Scenario, episodes: int, seed: int) -> EpisodeNoise:
    require_memory(noise_bytes(episodes, scenario.world.task.steps), f"{episodes:,} episodes")
    return draw_noise(generator(seed, "evaluation"), episodes, scenario.world.task.steps)


def pairing(strategies: int, episodes: int, one_per_episode: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Which strategy plays which episode, one entry per episode played (strategy-major): every strategy on
    the same episodes, or with ``one_per_episode`` strategy ``i`` on episode ``i``."""
    if one_per_episode:
        return np.arange(episodes), np.arange(episodes)
    return np.repeat(np.arange(strategies), episodes), np.tile(np.arange(episodes), strategies)


def evaluate(
    strategies: list[Strategy],
    scenario: Scenario,
    world: str,
    episodes: int,
    seed: int,
    one_per_episode: bool = False,
    noise: EpisodeNoise | None = None,
    mover: Mover | None = None,
) -> Evaluation:
    """Every strategy on the same ``episodes`` episodes (common random numbers), or with
    ``one_per_episode``, strategy ``i`` on episode ``i`` only. Results do not depend on the batch size
    (with a finite bid bias the draws of conflict resolution do). ``mover`` reuses a world built for
    this scenario (a physics world keeps its space)."""
    noise = noise if noise is not None else episode_noise(scenario, episodes, seed)
    dm = decision_maker(scenario, strategies)
    rng = generator(seed, "policy") if dm.needs_rng else None
    if one_per_episode and len(strategies) != episodes:
        raise ValueError("one_per_episode needs one strategy per episode")
    group_of, row_of = pairing(len(strategies), episodes, one_per_episode)
    shape = (1, episodes) if one_per_episode else (len(strategies), episodes)
    mover = mover if mover is not None else make_world(scenario, world)
    task, speed = scenario.world.task, scenario.world.target
    out = np.empty(len(group_of))
    b = scenario.evaluation.batch
    for start in range(0, len(group_of), b):
        sl = slice(start, start + b)
        out[sl] = rollout(mover, dm.policy(group_of[sl], task.steps, rng), task, speed, noise.subset(row_of[sl])).payoff
    return Evaluation(out.reshape(shape))


def record(
    path: Path,
    strategies: list[Strategy],
    scenario: Scenario,
    *,
    world: str,
    episodes: int,
    seed: int,
    one_per_episode: bool = False,
) -> None:
    """Re-run the first ``episodes`` episodes of every strategy (or, with ``one_per_episode``, the first
    ``episodes`` episodes) with a trace, into a recording. Episodes are independent of the batch they
    run in, so these are the same episodes as scored."""
    strategies = strategies[:episodes] if one_per_episode else strategies
    group, rows = pairing(len(strategies), episodes, one_per_episode)
    noise = episode_noise(scenario, episodes, seed).subset(rows)
    dm = decision_maker(scenario, strategies)
    policy = dm.policy(group, scenario.world.task.steps, generator(seed, "policy") if dm.needs_rng else None, record=True)
    out = rollout(make_world(scenario, world), policy, scenario.world.task, scenario.world.target, noise, trace=True)
    task = scenario.world.task
    with Recording(path, "anytime-evaluate", episode_blueprint()) as rec:
        log_episodes(
            rec.rec, out.trace, policy.fired, policy.sensed, strategies, group, np.arange(len(group)),
            task.detection_radius, task.tracking_distance,
            obstacles=scenario.world.physics.obstacles if world == "physics" else None,
        )  # fmt: skip
