"""The execution system of the paper's Figure 1: it plays the current strategy in the physics
world, keeps what it saw, runs the monitors, and adopts a better strategy from the learner.

Nothing here learns and nothing here knows the world's settings: the monitors see only what a
tracker can observe (speed and turn samples), and the adoption rule scores on the learner's model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ...agents.rules import Strategy
from ...learning.samuel import Hypothesis, Learner
from ...monitor.config import MonitorConfig
from ...monitor.drift import GaussianMonitor
from ...monitor.observe import target_samples
from ...world.physics import PhysicsWorld
from ...world.rollout import rollout
from ...world.task import TargetSpeed, TaskParams, draw_noise
from ..config.scenario import Scenario
from ..runtime.build import decision_maker


@dataclass(frozen=True)
class Observation:
    """What one executed episode showed the execution system."""

    episode: int
    payoff: float
    speeds: np.ndarray  # target speed samples
    turns: np.ndarray  # target turn samples (deg)
    trace: dict[str, np.ndarray]  # Trace.arrays() of the episode


@dataclass(frozen=True)
class RestartNotice:
    """What the monitor sends the learner: the model's new parameters."""

    episode: int
    target: TargetSpeed
    task: TaskParams | None = None


@dataclass
class RunLog:
    """What one run saw, per executed episode, for the result file and the recording."""

    payoff: list[float] = field(default_factory=list)
    strategy_id: list[int] = field(default_factory=list)
    env: list[tuple[float, float]] = field(default_factory=list)
    model: list[tuple[float, float]] = field(default_factory=list)
    samples: list[np.ndarray] = field(default_factory=list)
    p_mean: list[float] = field(default_factory=list)
    p_var: list[float] = field(default_factory=list)
    restarts: list[dict] = field(default_factory=list)
    adoptions: list[dict] = field(default_factory=list)
    traces: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (episode, positions (T+1, agent, xy))


class SpeedMonitor:
    """The paper's monitor: tests the target's speed (and, optionally, its turns [RG94]) against the
    model's parameters and, on a change, proposes the observed ones."""

    def __init__(self, config: MonitorConfig, target: TargetSpeed, task: TaskParams) -> None:
        self.config = config
        self.speed = GaussianMonitor(target.mean, target.sd, config.window, config.alpha, config.test_every)
        self.turn = GaussianMonitor(0.0, task.target_max_turn_deg / math.sqrt(3.0), config.window, config.alpha,
                                    config.test_every)  # fmt: skip

    def update(self, obs: Observation, task: TaskParams) -> RestartNotice | None:
        changed = False
        if self.config.speed:
            for x in obs.speeds:
                changed |= self.speed.update(x).change_detected
        if self.config.turn:
            for x in obs.turns:
                changed |= self.turn.update(x).change_detected
        if not changed:
            return None
        new_task = None
        if self.config.turn:  # a turn uniform in +- m has sd m / sqrt(3)
            new_task = replace(task, target_max_turn_deg=min(180.0, self.turn.sd * math.sqrt(3.0)))
        return RestartNotice(obs.episode, TargetSpeed(self.speed.mean, max(self.speed.sd, 0.0)), new_task)


class ExecutionSystem:
    """Holds the current strategy's decision maker, the monitors and the adoption rule, and logs
    every executed episode in ``log``. ``strategies`` lists every strategy ever in use; ids index it."""

    def __init__(
        self,
        scenario: Scenario,
        strategy: Strategy,
        learner: Learner,
        rng: np.random.Generator,
        adopt_rng: np.random.Generator,
        monitor: SpeedMonitor | None,
    ) -> None:
        self.scenario = scenario
        self.physics = PhysicsWorld(scenario.world.physics)
        self.learner = learner
        self.rng = rng
        self.adopt_rng = adopt_rng
        self.monitor = monitor
        self.strategies: list[Strategy] = [strategy]
        self.current_id = 0
        self._dm = decision_maker(scenario, [strategy])
        self.log = RunLog()

    @property
    def current(self) -> Strategy:
        return self.strategies[self.current_id]

    def execute(self, episode: int, env: TargetSpeed) -> Observation:
        """Play one episode of the physics world with the current strategy, under ``env``."""
        task = self.scenario.world.task
        noise = draw_noise(self.rng, 1, task.steps)
        rng = self.rng if self._dm.needs_rng else None
        out = rollout(self.physics, self._dm.policy(np.zeros(1, np.int64), task.steps, rng), task, env, noise, trace=True)
        arrays = out.trace.arrays()
        speeds, turns = target_samples(arrays)
        obs = Observation(episode, float(out.payoff[0]), speeds, turns, arrays)
        log, ac = self.log, self.scenario.anytime
        log.payoff.append(obs.payoff)
        log.strategy_id.append(self.current_id)
        log.env.append((env.mean, env.sd))
        log.samples.append(speeds)
        if ac.record and (episode - 1) % ac.record_every == 0:
            log.traces.append((episode, arrays["pos"][:, :, 0, :]))  # (T+1, agent, xy)
        return obs

    def check(self, obs: Observation) -> RestartNotice | None:
        """Run the monitors on what was seen; a notice when the model's parameters must change."""
        notice = self.monitor.update(obs, self.learner.task) if self.monitor is not None else None
        if notice is not None:
            t = notice.task or self.learner.task
            self.log.restarts.append({"episode": notice.episode, "mean": notice.target.mean, "sd": notice.target.sd,
                                      "max_turn_deg": t.target_max_turn_deg})  # fmt: skip
        return notice

    def note_model(self) -> None:
        """Log the monitor's statistics and the model's parameters after this episode."""
        speed = self.monitor.speed if self.monitor is not None else None
        self.log.p_mean.append(speed.p_mean if speed else float("nan"))
        self.log.p_var.append(speed.p_var if speed else float("nan"))
        self.log.model.append((self.learner.target.mean, self.learner.target.sd))

    def consider(self, hypothesis: Hypothesis, episode: int) -> bool:
        """The adoption rule: the hypothesis replaces the current strategy if it scores higher on the
        learner's current model, both on the same fresh episodes."""
        noise = draw_noise(self.adopt_rng, self.scenario.anytime.adopt_episodes, self.scenario.world.task.steps)
        pay, _ = self.learner.play([hypothesis.strategy, self.current], noise)
        hyp_score, cur_score = (float(x) for x in pay.mean(axis=1))
        if hyp_score <= cur_score:
            return False
        self.strategies.append(hypothesis.strategy.copy())
        self.current_id = len(self.strategies) - 1
        self._dm = decision_maker(self.scenario, [self.current])
        self.log.adoptions.append({"episode": episode, "generation": self.learner.generation, "strategy": self.current_id,
                                   "hypothesis": hyp_score, "current": cur_score})  # fmt: skip
        return True
