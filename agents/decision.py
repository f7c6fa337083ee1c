"""The decision maker: the one way a strategy is played, and the policy that plays compiled strategies
(the tables and the decision kernel are ``agents.tables``; the whole loop in one call, ``agents.playout``)."""

from __future__ import annotations

import numpy as np

from ..world.rollout import Mover, Outcome, Policy
from ..world.task import EpisodeNoise, Readings, TargetSpeed, TaskParams
from . import playout
from .rules import Strategy
from .sensors import N_SENSORS, STRAIGHT, time_value
from .settings import DecisionSettings
from .tables import SCALES, Choice, RuleTables, compile_strategies, decide


class DecisionMaker:
    """The one way a strategy is played, wherever it is played: the learner, adoption, execution,
    block scoring, ``evaluate`` and ``diagnose`` all compile through here, so a strategy is scored
    with the settings it was learned with.

    >>> from anytime_learning.agents.defaults import default_strategies
    >>> dm = DecisionMaker(default_strategies())
    >>> dm.tables.groups, dm.policy(np.zeros(3, np.int64), 20).bid_bias
    (3, inf)
    """

    def __init__(self, strategies: list[Strategy], settings: DecisionSettings = DecisionSettings()) -> None:  # noqa: B008
        self.strategies = strategies
        self.settings = settings
        self.tables = compile_strategies(strategies, settings.sd_weight, by_strength=settings.strength_conflict)

    @property
    def needs_rng(self) -> bool:
        return not np.isinf(self.settings.bid_bias)

    def policy(self, group: np.ndarray, steps: int, rng: np.random.Generator | None = None, record: bool = False) -> RulePolicy:
        """A policy in which episode ``i`` plays strategy ``group[i]``."""
        return RulePolicy(self.tables, group, steps, self.settings.bid_bias, rng, record)


class RulePolicy(Policy):
    """Plays compiled strategies: episode ``i`` uses strategy ``group[i]``.

    ``bid_bias = inf`` lets the strongest rule win; a finite bias makes each action bid the best
    strength among the rules that recommend it, raised to that power, and draws one.
    """

    def __init__(
        self,
        tables: RuleTables,
        group: np.ndarray,
        steps: int,
        bid_bias: float = np.inf,
        rng: np.random.Generator | None = None,
        record: bool = False,
    ) -> None:
        if not np.isinf(bid_bias) and rng is None:
            raise ValueError("a finite bid bias needs a random generator")
        self.tables = tables
        self.group = np.asarray(group, np.int64)
        self.steps = steps
        self.bid_bias = float(bid_bias)
        self.rng = rng
        self.record = record

    def reset(self, n: int) -> None:
        if n != len(self.group):
            raise ValueError(f"policy built for {len(self.group)} episodes, world has {n}")
        self.last_turn = np.full(n, STRAIGHT, np.int64)
        self.fired = np.full((n, self.steps), -1, np.int64)
        self.kind = np.full((n, self.steps), -1, np.int8)  # how the fired rule matched: see MATCH_*
        self.sensed: list[np.ndarray] = []
        self.turn_out = np.empty(n)
        self.speed_out = np.empty(n)
        self._values = np.empty((N_SENSORS, n), np.int64)

    def act(self, readings: Readings) -> tuple[np.ndarray, np.ndarray]:
        tb = self.tables
        n = len(self.group)
        u = np.empty(0) if np.isinf(self.bid_bias) else self.rng.random(n)
        t_value = time_value(readings.t, self.steps)
        out = Choice(self.turn_out, self.speed_out, self.fired, self.kind, self._values)
        decide(tb, SCALES, self.group, readings.values, readings.t, t_value, self.last_turn, self.bid_bias, u, out)
        if self.record:
            self.sensed.append(self._values.copy())
        return self.turn_out.copy(), self.speed_out.copy()

    def playout(self, mover: Mover, task: TaskParams, speed: TargetSpeed, noise: EpisodeNoise, threads: int) -> Outcome | None:
        """The whole loop in one compiled call where the mover allows it (``agents.playout``)."""
        return playout.play(mover, self, task, speed, noise, threads)
