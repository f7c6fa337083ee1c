"""Configuration of the anytime loop (``anytime:`` in a scenario): the schedule, the learning clock,
adoption and block scoring. The schedule has no default: a scenario states it (``table1.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from ...world.effects import Effects
from ...world.fields import bounded, documented, one_of
from ...world.params import TaskParams
from .conditions import CONDITIONS

__all__ = ["CONDITIONS", "AnytimeConfig", "Segment"]


@dataclass(frozen=True)
class Segment:
    """Executed episodes ``first``..``last`` (1-based, inclusive) see target speed N(mean, sd) and, if
    given, this turn range of the target and these physics effects instead of the task's and
    ``world.physics.effects`` (no monitor is told them)."""

    first: int = bounded(1, 1)
    last: int = bounded(1, 1)
    mean: float = bounded(250.0, 0.0, 2000.0)
    sd: float = bounded(33.3, 0.0, 1000.0)
    effects: Effects | None = None
    max_turn_deg: float | None = bounded(
        None, 0.0, 180.0, doc="the target's turn range (task.target_max_turn_deg); none: the task's"
    )

    def task(self, task: TaskParams) -> TaskParams:
        """The task the physics world plays in this segment."""
        return task if self.max_turn_deg is None else replace(task, target_max_turn_deg=self.max_turn_deg)


@dataclass(frozen=True)
class AnytimeConfig:
    episodes: int = bounded(700, 1, 1_000_000)
    block: int = bounded(10, 1, 1_000_000)
    learning_episodes_per_executed: int = bounded(1000, 0, 10_000_000, doc="the learning clock")
    schedule: tuple[Segment, ...] = ()
    block_eval_episodes: int = bounded(1000, 1, 10_000_000)
    rescore_repeats: bool = documented(
        False,
        "score a block whose strategy scored an earlier block of its segment again on fresh episodes (true), "
        "or give it that score (false)",
    )
    adopt_episodes: int = bounded(100, 1, 1_000_000)
    initial_strategy: str = one_of("pursue", ("pursue", "pursue-slow", "close-in"))
    seeds: int = bounded(5, 1, 10_000)
    record: bool = True
    record_every: int = bounded(1, 1, 1_000_000, doc="episodes drawn in Rerun")
    conditions: tuple[str, ...] = one_of(("anytime", "baseline"), CONDITIONS)

    def segment(self, episode: int) -> Segment:
        for s in self.schedule:
            if s.first <= episode <= s.last:
                return s
        raise ValueError(f"episode {episode} is outside the schedule")

    def check(self) -> str | None:
        """Why the schedule is inconsistent, starting with the key it is about (under ``anytime.``), or None."""
        if not self.schedule:
            return "schedule: empty; list the segments {first, last, mean, sd}"
        expect = 1
        for k, s in enumerate(self.schedule):
            if s.first != expect:
                return f"schedule[{k}].first: {s.first}, expected {expect} (segments must be contiguous from 1)"
            if s.last < s.first:
                return f"schedule[{k}].last: {s.last} is before first {s.first}"
            if (s.last - s.first + 1) % self.block:  # a block is scored as one strategy in one setting
                return (f"block: {self.block} does not divide schedule[{k}] (episodes {s.first}-{s.last}, "
                        f"{s.last - s.first + 1} episodes), so a block would cross the change; allowed: a block that "
                        "divides every segment's length")  # fmt: skip
            expect = s.last + 1
        if expect - 1 != self.episodes:
            return f"episodes: {self.episodes}, but the schedule ends at episode {expect - 1}"
        if not self.conditions or len(set(self.conditions)) != len(self.conditions):
            return f"conditions: {list(self.conditions)}; allowed: each of {', '.join(CONDITIONS)} at most once"
        return None
