"""The execution system of the paper's Figure 1: it plays the current strategy in the physics
world, keeps what it saw, runs the monitors, and adopts a better strategy from the learner.

Nothing here learns and nothing here knows the world's settings: the monitors see only what the
execution system logs (speed and turn samples, whole episodes), and the adoption rule scores on
the learner's model.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from scipy import stats

from ...agents.rules import Strategy
from ...learning.samuel import Hypothesis
from ...monitor.fitting import effect_summary
from ...monitor.model_monitor import ModelMonitor
from ...monitor.observation import observe
from ...monitor.observe import target_samples
from ...monitor.replay import EpisodeLog
from ...monitor.speed import Observation, RestartNotice, SpeedMonitor
from ...monitor.verdict import ModelFit
from ...world.effects import Effects
from ...world.params import ModelParams, TargetSpeed, TaskParams
from ...world.physics import PhysicsWorld
from ...world.rollout import episodes_of, rollout
from ...world.task import EpisodeNoise, draw_noise, noise_width
from ..config.scenario import Scenario
from ..runtime.build import decision_maker
from .events import Adoption, PerformanceCheck, Refinement, Restart


class LearnerPort(Protocol):
    """What the execution system sees of the learning system, and no more: the model it learns on (read only), a
    scorer on that model (the adoption test and the performance monitor score strategies on given episodes), and the
    one change it may make inside an epoch, a refinement of the speed law. Restarts go through the anytime loop."""

    @property
    def target(self) -> TargetSpeed: ...

    @property
    def task(self) -> TaskParams: ...

    @property
    def model(self) -> ModelParams: ...

    @property
    def epoch(self) -> int: ...

    @property
    def generation(self) -> int: ...

    def play(self, strategies: list[Strategy], noise: EpisodeNoise) -> tuple[np.ndarray, object]:
        """Payoffs (strategies, episodes) of ``strategies`` on the model's ``noise`` episodes."""
        ...

    def refine(self, target: TargetSpeed) -> None: ...


@dataclass
class _Ahead:
    """Episodes played in one batch: the setting and strategy they were played under (``key``), their
    uniforms (rows in draw order), what they showed, and the next one to hand out."""

    key: tuple
    u: np.ndarray
    arrays: dict[str, np.ndarray]
    next: int = 0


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
    restarts: list[Restart] = field(default_factory=list)
    adoptions: list[Adoption] = field(default_factory=list)
    model_fits: list[ModelFit] = field(default_factory=list)
    disagreements: list[dict] = field(default_factory=list)
    performance: list[PerformanceCheck] = field(default_factory=list)  # performance-triggered checks
    refinements: list[Refinement] = field(default_factory=list)  # speed-law refinements inside an epoch (no restart)
    model_effects: list[dict] = field(default_factory=list)  # the learner's model, per episode
    statistic: list[float] = field(default_factory=list)  # a sequential detector's statistic, per episode
    generation: list[int] = field(default_factory=list)  # the learner's generations done, per episode
    physics_effects: list[dict] = field(default_factory=list)  # the world's settings, per episode (observer only)
    traces: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (episode, positions (T+1, agent, xy))


def physics_settings(scenario: Scenario, effects: Effects) -> dict:
    """The physics world's settings in the catalogue's terms (for the recording and results only)."""
    p = scenario.world.physics
    out = {}
    if p.vehicle == "ideal":  # the boat has no lag or clamp of the catalogue's form: its response follows from forces
        i = p.ideal
        out = {"speed_lag": [i.tracker.speed_time_constant, i.target.speed_time_constant],
               "turn_rate_limit": [i.tracker.max_turn_rate_deg, i.target.max_turn_rate_deg]}  # fmt: skip
    for name in effects.active():
        e = getattr(effects, name)
        out[name] = [float(x) for x in (e.velocity if name == "current" else [getattr(e, f) for f in vars(e)])]
    return out


class ExecutionSystem:
    """Holds the current strategy's decision maker, the monitors and the adoption rule, and logs
    every executed episode in ``log``. ``strategies`` lists every strategy ever in use; ids index it."""

    def __init__(
        self,
        scenario: Scenario,
        strategy: Strategy,
        learner: LearnerPort,
        rng: np.random.Generator,
        adopt_rng: np.random.Generator,
        monitor: SpeedMonitor | None,
        model_monitor: ModelMonitor | None = None,
        perf_rng: np.random.Generator | None = None,
        record_rng: np.random.Generator | None = None,
    ) -> None:
        self.scenario = scenario
        self._worlds: dict[Effects, PhysicsWorld] = {}
        self.learner = learner
        self.rng = rng
        self.adopt_rng = adopt_rng
        self.monitor = monitor
        self.model_monitor = model_monitor
        self.perf_rng = perf_rng
        self.record_rng = record_rng  # the pose tracker's noise (``monitor.observation``) in the model monitor's record
        if model_monitor is not None and record_rng is None and not scenario.diagnosis.privileged:
            raise ValueError("the model monitor's record of the episodes needs a generator for the pose tracker's noise")
        self.strategies: list[Strategy] = [strategy]
        self.current_id = 0
        self._dm = decision_maker(scenario, [strategy])
        self._ahead: _Ahead | None = None  # episodes played ahead and not yet handed out
        self._since = 0  # the last restart: the performance test looks at episodes after it
        self._predictions: dict[tuple[int, int], float] = {}  # (strategy id, model epoch) -> predicted payoff
        self._expected: list[float] = []  # per executed episode: the model's prediction for the strategy that played
        self.log = RunLog()

    @property
    def current(self) -> Strategy:
        return self.strategies[self.current_id]

    def world(self, effects: Effects) -> PhysicsWorld:
        if effects not in self._worlds:
            self._worlds[effects] = PhysicsWorld(replace(self.scenario.world.physics, effects=effects))
        return self._worlds[effects]

    def execute(self, episode: int, env: TargetSpeed, effects: Effects | None = None,
                task: TaskParams | None = None, ahead: int = 1) -> Observation:  # fmt: skip
        """Play one episode of the physics world with the current strategy, under ``env`` (and, if
        given, ``task``: a target that turns differently).

        ``ahead``: how many episodes from this one on are known to share its setting. Those are played
        in one batch with the current strategy and handed out one by one; a new strategy discards the
        rest of the batch, and their draws are played again with it. Episodes do not depend on their
        batch, so the observations are those of one-at-a-time play."""
        task = self.scenario.world.task if task is None else task
        effects = self.scenario.world.physics.effects if effects is None else effects
        key = (self.current_id, env, effects, task)
        b = self._ahead
        if b is None or b.key != key or b.next == len(b.u):
            b = self._ahead = self._play_ahead(key, 1 if self._dm.needs_rng else max(ahead, 1))
        i, b.next = b.next, b.next + 1
        one = episodes_of(b.arrays, slice(i, i + 1))
        speeds, turns = target_samples(one)
        log = EpisodeLog.from_arrays(one, np.array([self.current_id]), b.u[i : i + 1])
        if self.model_monitor is not None and not self.scenario.diagnosis.privileged:
            log = observe(log, self.scenario.monitor.observation, self.record_rng)
        obs = Observation(episode, float(one["payoff"][0]), speeds, turns, one, log)
        log, ac = self.log, self.scenario.anytime
        log.payoff.append(obs.payoff)
        log.strategy_id.append(self.current_id)
        log.env.append((env.mean, env.sd))
        log.samples.append(speeds)
        log.physics_effects.append(physics_settings(self.scenario, effects))
        if ac.record and (episode - 1) % ac.record_every == 0:
            log.traces.append((episode, one["pos"][:, :, 0, :]))  # (T+1, agent, xy)
        return obs

    def _play_ahead(self, key: tuple, n: int) -> _Ahead:
        """The next ``n`` episodes (first those drawn and not handed out, then fresh draws) played with the
        current strategy."""
        _, env, effects, task = key
        left = self._ahead.u[self._ahead.next :] if self._ahead is not None else np.empty((0, noise_width(task.steps)))
        if left.shape[1] != noise_width(task.steps):
            raise RuntimeError("episodes drawn ahead for another task were left unplayed")
        noise = draw_noise(self.rng, max(n - len(left), 0), task.steps)
        if len(left):
            noise = EpisodeNoise(np.concatenate([left, noise.u]))
        rng = self.rng if self._dm.needs_rng else None
        out = rollout(self.world(effects), self._dm.policy(np.zeros(noise.n, np.int64), task.steps, rng), task, env,
                      noise, trace=True)  # fmt: skip
        return _Ahead(key, noise.u, {**out.trace.arrays(), "payoff": out.payoff})

    def check(self, obs: Observation) -> RestartNotice | None:
        """Run the monitors on what was seen; a notice when the learner's model must change. A
        refinement of the parameters inside an epoch goes to the learner's model without a restart."""
        speed = self.monitor.update(obs, self.learner.task) if self.monitor is not None else None
        if self.monitor is not None and self.monitor.refinement is not None:
            self.learner.refine(self.monitor.refinement)
            self.log.refinements.append(Refinement(obs.episode, self.learner.target.mean, self.learner.target.sd))
        model, reason = None, None
        mm = self.model_monitor
        if mm is not None:
            mm.update(obs.episode, obs.log, self.strategies, self.learner.target)
            model, reason = mm.changed, "model"
            drop = self._performance_drop(obs.episode)  # always: it keeps the per-episode predictions
            if speed is None and model is None and drop:
                mm.check_now(obs.episode, self.strategies, self.learner.target)
                model, reason = mm.changed, "performance"
                self.log.performance.append(PerformanceCheck(obs.episode, model is not None, mm.disagreement is not None))
                if model is None:  # nothing to fit: restart learning on the model it has
                    model = mm.model
            self._note_model_monitor(mm)
        if speed is None and model is None:
            return None
        notice = RestartNotice(obs.episode, speed.target if speed else self.learner.target, speed.task if speed else None,
                               model, "speed" if speed and model is None else (reason or "speed"))  # fmt: skip
        t = notice.task or self.learner.task
        self.log.restarts.append(Restart(notice.episode, notice.target.mean, notice.target.sd, t.target_max_turn_deg,
                                         notice.reason, effect_summary(model) if model is not None else None))  # fmt: skip
        self._since = obs.episode
        return notice

    def _note_model_monitor(self, mm: ModelMonitor) -> None:
        if len(mm.fits) > len(self.log.model_fits):
            self.log.model_fits += mm.fits[len(self.log.model_fits) :]
        if mm.disagreement is not None:
            self.log.disagreements.append(mm.disagreement)

    def _performance_drop(self, episode: int) -> bool:
        """The executed payoffs of the last window significantly below what the model predicted for
        the strategies that played them (a one-sided t-test of the differences), all since the last restart."""
        cfg = self.scenario.monitor.model
        w = cfg.performance_window
        if self.perf_rng is None:
            return False
        key = (self.current_id, self.learner.epoch)
        if key not in self._predictions:
            noise = draw_noise(self.perf_rng, 100, self.scenario.world.task.steps)
            pay, _ = self.learner.play([self.current], noise)
            self._predictions[key] = float(pay.mean())
        self._expected.append(self._predictions[key])
        if episode - self._since < w:
            return False
        d = np.asarray(self.log.payoff[-w:]) - np.asarray(self._expected[-w:])
        drop = (
            bool(d.mean() < 0) if np.ptp(d) == 0 else stats.ttest_1samp(d, 0.0, alternative="less").pvalue < cfg.performance_alpha
        )
        if drop:
            self._since = episode  # one trigger per window
        return drop

    def note_model(self) -> None:
        """Log the monitor's statistics and the model's parameters after this episode."""
        speed = self.monitor.speed if self.monitor is not None else None
        self.log.p_mean.append(speed.p_mean if speed else float("nan"))
        self.log.p_var.append(speed.p_var if speed else float("nan"))
        self.log.model.append((self.learner.target.mean, self.learner.target.sd))
        self.log.model_effects.append(effect_summary(self.learner.model))
        self.log.statistic.append(float(speed.statistic) if speed else float("nan"))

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
        self._since = episode
        self.log.adoptions.append(Adoption(episode, self.learner.generation, self.current_id, hyp_score, cur_score))
        return True
