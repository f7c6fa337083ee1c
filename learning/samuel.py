"""The SAMUEL learner: a population of rule strategies evolving on the kinematic model.

The anytime system never lets it touch the physics world: it is given the task, the target's speed
parameters and the model's parameters, and the execution system changes them through
:meth:`Learner.restart`. Only the ceiling study hands it another world (:meth:`Learner.practise_in`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ..agents.decision import DecisionMaker
from ..agents.defaults import default_strategies, random_strategy
from ..agents.rules import Strategy
from ..world.ensemble import members
from ..world.model import KinematicModel
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.rollout import Mover, rollout
from ..world.task import EpisodeNoise, draw_noise
from . import operators as op
from .config import LearnerConfig, Shares
from .selection import select
from .strength import profit_share
from .toolbox import Toolbox, toolbox


@dataclass
class Case:
    """The best strategy of an earlier epoch, keyed by the model parameters it was learned for."""

    key: np.ndarray
    strategy: Strategy
    score: float


@dataclass
class Hypothesis:
    strategy: Strategy
    score: float  # on the extraction episodes of the model
    generation: int


@dataclass
class LearnerState:
    """What learning has made so far. A state file saves it with the learner's generator and with what the learner
    learns for (the target's speed law and turn range), which stay on the :class:`Learner`."""

    population: list[Strategy] = field(default_factory=list)
    generation: int = 0
    epoch: int = 0
    cases: list[Case] = field(default_factory=list)
    hypothesis: Hypothesis | None = None
    best: Hypothesis | None = None  # the best hypothesis so far by the adoption rule (see keep_best)
    history: list[dict] = field(default_factory=list)
    fitness: np.ndarray | None = None  # of the last evaluated population
    baseline: float | None = None  # S97's moving baseline of fitness (with baseline_rate > 0)


@dataclass
class Learner:
    """SAMUEL's generation cycle: ``step()`` runs one generation. Its settings (``config``) stay fixed; what it
    learns for (the task, the target's speed law, the model) changes by the execution system's notices; what it
    has learned is its ``state``; ``threads`` and ``episodes_played`` say how it ran, and are not saved."""

    config: LearnerConfig
    task: TaskParams
    target: TargetSpeed
    model: ModelParams
    rng: np.random.Generator
    state: LearnerState = field(default_factory=LearnerState)
    threads: int = 1  # threads that play the model's episodes (the results do not depend on it)
    episodes_played: int = 0  # model episodes played since this learner was made or loaded (a statistic)

    @property
    def generation(self) -> int:
        """Generations run so far: the learning clock, as the execution system reads it (``LearnerPort``)."""
        return self.state.generation

    @property
    def epoch(self) -> int:
        """Restart notices taken so far."""
        return self.state.epoch

    def __post_init__(self) -> None:
        self._world = self._model_world(self.model)
        if not self.state.population:
            self.state.population = self.new_population(self.config.initial)

    # ------------------------------------------------------------ populations

    def new_population(self, shares: Shares, survivors: list[Strategy] | None = None) -> list[Strategy]:
        """Default, random, surviving and remembered strategies in the given shares."""
        p = self.config.population
        w = np.array([shares.cases if self.state.cases else 0.0, shares.survivors if survivors else 0.0,
                      shares.default, shares.random])  # fmt: skip
        if w.sum() <= 0:
            w = np.array([0.0, 0.0, 0.0, 1.0])
        counts = np.floor(w / w.sum() * p).astype(int)
        counts[int(np.argmax(w))] += p - counts.sum()
        n_case, n_surv, n_def, n_rand = counts
        out: list[Strategy] = []
        if n_case:
            out += self._from_cases(n_case)
        if n_surv:
            out += [s.copy() for s in survivors[:n_surv]]  # type: ignore[index]
            n_rand += n_surv - min(n_surv, len(survivors))  # type: ignore[arg-type]
        defaults = default_strategies()
        out += [defaults[i % len(defaults)].copy() for i in range(n_def)]
        out += [random_strategy(self.rng, self.config.random_rules) for _ in range(n_rand)]
        return out

    def _from_cases(self, n: int) -> list[Strategy]:
        key = self.key()
        d = np.array([np.linalg.norm(c.key - key) for c in self.state.cases])
        near = np.argsort(d, kind="stable")[: self.config.restart.nearest_cases]
        return [self.state.cases[near[i % len(near)]].strategy.copy() for i in range(n)]

    def key(self) -> np.ndarray:
        """The model parameters that name an epoch (for the case memory)."""
        return np.array([self.target.mean, self.target.sd, self.task.target_max_turn_deg])

    def restart(self, target: TargetSpeed, model: ModelParams | None = None, task: TaskParams | None = None) -> None:
        """A restart notice: remember this epoch's best, take the new parameters, rebuild the population."""
        best = self.state.hypothesis or self.extract_hypothesis()
        self.state.cases.append(Case(self.key(), best.strategy.copy(), best.score))
        self.target = target
        if task is not None:
            self.task = task
        if model is not None:
            self.use_model(model)
        policy = self.config.restart.policy
        shares = self.config.restart.paper if policy == "paper" else self.config.restart.case
        ranked = [self.state.population[i] for i in np.argsort(-self._last_fitness(), kind="stable")]
        self.state.population = self.new_population(shares, survivors=ranked)
        self.state.hypothesis = None
        self.state.epoch += 1

    def refine(self, target: TargetSpeed) -> None:
        """A refinement of the speed law inside an epoch: the model's parameters change, the population stays."""
        self.target = target

    def use_model(self, model: ModelParams) -> None:
        """Go on learning on a refitted model of the same world: the population, its strengths and the best so
        far stay (the adoption rule replays the best on the new model); only the episodes change."""
        self.model = model
        self._world = self._model_world(model)

    def practise_in(self, world: Mover) -> None:
        """Play every episode in ``world`` from now on, in place of the model: the ceiling study's arm that
        practises in the physics world itself, to measure what the model costs the learner there. Nothing of
        the anytime system calls it. A restart on a new target stays in ``world`` (the ceiling race's recovery);
        only a new model (:meth:`use_model`, or a restart given one) goes back to a model."""
        self._world = world

    def _model_world(self, model: ModelParams) -> KinematicModel:
        """The model the episodes are played on: ``model``, or with robust learning an ensemble around it."""
        r = self.config.robust
        return KinematicModel.over(members(model, r.models, r.spread)) if r.models > 1 else KinematicModel(model)

    def _last_fitness(self) -> np.ndarray:
        f = self.state.fitness
        return f if f is not None and len(f) == len(self.state.population) else np.zeros(len(self.state.population))

    # ------------------------------------------------------------ evaluation

    def evaluate(self, strategies: list[Strategy], episodes: int, record: bool = False):
        """Every strategy on the same fresh model episodes; returns (payoff (S, E), policy)."""
        noise = draw_noise(self.rng, episodes, self.task.steps)
        return self.play(strategies, noise, record)

    def play(self, strategies: list[Strategy], noise: EpisodeNoise, record: bool = False):
        """Every strategy on the given episodes of the current model: (payoff (S, E), policy)."""
        c = self.config
        n = noise.n
        group = np.repeat(np.arange(len(strategies)), n)
        policy = DecisionMaker(strategies, c.decision).policy(group, self.task.steps, self.rng, record=record)
        out = rollout(self._world, policy, self.task, self.target, noise.repeat(len(strategies)), threads=self.threads)
        self.episodes_played += len(strategies) * n
        return out.payoff.reshape(len(strategies), n), policy

    def extract_hypothesis(self) -> Hypothesis:
        """The best of the top share of the population, re-tested on fresh common episodes."""
        c = self.config
        k = max(1, int(np.ceil(c.hypothesis_top * len(self.state.population))))
        top = np.argsort(-self._last_fitness(), kind="stable")[:k]
        pay, _ = self.evaluate([self.state.population[i] for i in top], c.hypothesis_episodes)
        scores = pay.mean(axis=1)
        b = int(np.argmax(scores))
        self.state.hypothesis = Hypothesis(self.state.population[top[b]].copy(), float(scores[b]), self.state.generation)
        return self.state.hypothesis

    def keep_best(self, episodes: int) -> Hypothesis:
        """The adoption rule, offline: the latest hypothesis replaces the best so far if it scores
        higher on the same fresh model episodes. A learner run alone answers with this one, so a
        late unlucky extraction never throws away a better strategy found earlier."""
        h = self.state.hypothesis or self.extract_hypothesis()
        if self.state.best is None:
            self.state.best = h
        elif h.generation != self.state.best.generation:
            pay, _ = self.play([h.strategy, self.state.best.strategy], draw_noise(self.rng, episodes, self.task.steps))
            if pay[0].mean() > pay[1].mean():
                self.state.best = Hypothesis(h.strategy.copy(), h.score, h.generation)
        return self.state.best

    # ------------------------------------------------------------ one generation

    def step(self) -> dict:
        c, o = self.config, self.config.operators
        tools = toolbox(c)  # built from the settings by name (cached per settings): a learner holds no functions
        pop = self.state.population
        e_n = c.episodes
        pay, policy = self.evaluate(pop, e_n, record=True)
        fitness = pay.mean(axis=1)
        self.state.fitness = fitness
        flat = pay.ravel()
        profit_share(pop, policy.fired, flat, e_n, c.strength_rate, c.activity_rate)
        learns = o.clustering or o.lamarckian  # the operators that read the episodes' experience
        values = np.stack(policy.sensed).transpose(2, 0, 1) if learns else None  # (rows, T, 6)
        counts: Counter[str] = Counter()
        labels = []
        for g, st in enumerate(pop):
            rows = slice(g * e_n, (g + 1) * e_n)
            exp = op.Experience(flat[rows], policy.fired[rows], policy.kind[rows], values[rows]) if learns else None
            lab = op.clusters(len(st), exp, o.high_payoff) if o.clustering else np.arange(len(st))
            if o.lamarckian:
                st, lab = tools.lamarck(st, exp, lab, self.rng, counts)
            st, lab = tools.tidy(st, lab, counts)
            st.age = st.age + 1
            pop[g] = st
            labels.append(lab)
        record = {
            "generation": self.state.generation,
            "epoch": self.state.epoch,
            "best": float(fitness.max()),
            "mean": float(fitness.mean()),
            "rules": float(np.mean([len(s) for s in pop])),
        }
        if (self.state.generation + 1) % c.hypothesis_every == 0:
            self.extract_hypothesis()
        record["hypothesis"] = self.state.hypothesis.score if self.state.hypothesis else None
        self.state.population = self._reproduce(pop, labels, fitness, counts, tools)
        record["operators"] = dict(sorted(counts.items()))
        self.state.history.append(record)
        self.state.generation += 1
        return record

    def _reproduce(self, pop: list[Strategy], labels: list[np.ndarray], fitness: np.ndarray, counts: Counter,
                   tools: Toolbox) -> list[Strategy]:  # fmt: skip
        c = self.config
        p = len(pop)
        ranked = np.argsort(-fitness, kind="stable")
        out = [pop[i].copy() for i in ranked[: min(c.elitism, p)]]
        if c.baseline_rate > 0:  # S97: fitness less a moving baseline of the population's mean
            m = float(fitness.mean())
            b = self.state.baseline
            self.state.baseline = m if b is None else (1 - c.baseline_rate) * b + c.baseline_rate * m
        parents = select(self.rng, fitness, p - len(out), c.selection, c.rank_pressure, c.threshold_share,
                         self.state.baseline if c.baseline_rate > 0 else 0.0)  # fmt: skip
        parents = parents[self.rng.permutation(len(parents))]
        children, crossed, dropped = tools.breed(pop, labels, parents, p - len(out), self.rng)
        if crossed:
            counts["crossover"] += crossed
        if children:
            counts["dropped"] += dropped
        out += children
        return out
