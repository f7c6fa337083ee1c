"""What the execution system records when it acts: the entries of a run's log besides its per-episode series.

Frozen dataclasses between the loop, the result file and the recording; ``dataclasses.asdict`` makes each the
plain mapping the run record holds (``experiments.loop.anytime``), field for field.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Restart:
    """A restart notice the loop acted on: the speed law (and turn range) learning restarts with, why, and the
    model's effects when the model monitor changed the model."""

    episode: int
    mean: float
    sd: float
    max_turn_deg: float
    reason: str | None
    model: dict | None


@dataclass(frozen=True)
class Adoption:
    """A hypothesis that beat the current strategy on the model: the new strategy's id, and both scores."""

    episode: int
    generation: int
    strategy: int
    hypothesis: float
    current: float


@dataclass(frozen=True)
class Refinement:
    """The speed law refined inside an epoch: the model's parameters change, the population stays."""

    episode: int
    mean: float
    sd: float


@dataclass(frozen=True)
class PerformanceCheck:
    """A check the performance monitor triggered: whether the model changed, and whether no model agreed."""

    episode: int
    model_changed: bool
    disagreement: bool
