"""SAMUEL's settings (``learning:`` in a scenario). Defaults follow the published SAMUEL where it
gives a number (see the comments); the rest are ours, chosen for the 20-step cat-and-mouse task."""

from __future__ import annotations

from dataclasses import dataclass

from ..agents.settings import DecisionSettings
from ..world.fields import bounded, one_of


@dataclass(frozen=True)
class Shares:
    """Where the strategies of a new population come from (fractions, normalised on use)."""

    survivors: float = bounded(0.0, 0.0, 1.0)
    default: float = bounded(0.5, 0.0, 1.0)
    random: float = bounded(0.5, 0.0, 1.0)
    cases: float = bounded(0.0, 0.0, 1.0)


@dataclass(frozen=True)
class RestartConfig:
    """How the population is rebuilt after a restart notice."""

    policy: str = one_of("paper", ("paper", "case"))
    paper: Shares = Shares(survivors=0.5, default=0.25, random=0.25)
    case: Shares = Shares(survivors=0.25, default=0.125, random=0.125, cases=0.5)
    nearest_cases: int = bounded(5, 1, 100)


OFFSPRING = ("crossover", "mutation", "creep", "dedupe", "cap")  # the paper's order: the one learning.breed fuses
LAMARCKIAN = ("specialize", "generalize", "avoid", "merge")  # the registry's order (each drawn in a fresh order anyway)


@dataclass(frozen=True)
class OperatorConfig:
    """Genetic and Lamarckian operators; a rate of 0 switches an operator off."""

    crossover: float = bounded(0.8, 0.0, 1.0, doc="per pair of parents")
    clustering: bool = False  # off: it slowed learning on this task (normal.yaml gives the numbers)
    mutation: float = bounded(0.02, 0.0, 1.0, doc="per rule")
    creep: float = bounded(0.05, 0.0, 1.0, doc="per rule")
    lamarckian: bool = False  # off: they pay per generation only late, and cost time (normal.yaml gives the numbers)
    specialize: float = bounded(0.5, 0.0, 1.0, doc="per strategy per generation")
    generalize: float = bounded(0.5, 0.0, 1.0)
    avoid: float = bounded(0.3, 0.0, 1.0)
    merge: float = bounded(0.2, 0.0, 1.0)
    delete: bool = True
    new_rules: int = bounded(2, 0, 64, doc="S97: 2 new rules per generation")
    incubation: int = bounded(5, 0, 1000, doc="S97: no DELETE in a rule's first 5")
    delete_activity: float = bounded(0.1, 0.0, 1.0, doc="S97: activity < 0.1")
    delete_strength: float = bounded(0.15, -1.0, 1.0)
    high_payoff: float = bounded(0.9, 0.0, 1.0)
    low_payoff: float = bounded(0.3, 0.0, 1.0)
    offspring: tuple[str, ...] = one_of(OFFSPRING, OFFSPRING, doc="what makes a child, in order (by name)")
    lamarckian_operators: tuple[str, ...] = one_of(LAMARCKIAN, LAMARCKIAN, doc="which make new rules (with lamarckian)")

    def __post_init__(self) -> None:
        if len(set(self.lamarckian_operators)) != len(self.lamarckian_operators):
            raise ValueError(f"lamarckian_operators {list(self.lamarckian_operators)}: list each at most once")
        names = list(self.offspring)
        if "crossover" in names[1:]:
            raise ValueError(f"offspring {names}: crossover pairs the parents, so it comes first, and once")
        if "crossover" in names and "cap" not in names:
            raise ValueError(f"offspring {names}: a child of crossover can hold both parents' rules; list cap after it "
                             "so that none has more than max_rules")  # fmt: skip


@dataclass(frozen=True)
class RobustConfig:
    """Robust learning: each generation's episodes are spread over ``models`` kinematic models, the model and
    perturbations of its dynamics by a relative ``spread`` (``world.ensemble``), so a strategy cannot exploit
    one model's errors. 1 model: the model alone."""

    models: int = bounded(1, 1, 64, doc="the model, then models - 1 perturbed")
    spread: float = bounded(0.0, 0.0, 2.0, doc="sd of the log of each dynamic parameter")


@dataclass(frozen=True)
class LearnerConfig:
    population: int = bounded(50, 2, 10_000, doc="the paper: 50")
    episodes: int = bounded(20, 1, 100_000, doc="the paper: 20 per generation")
    selection: str = one_of("sus", ("sus", "rank", "threshold"))
    rank_pressure: float = bounded(1.6, 1.0, 2.0, doc="linear ranking")
    threshold_share: float = bounded(0.25, 0.01, 1.0, doc="S97: the top 25% reproduce")
    baseline_rate: float = bounded(0.0, 0.0, 1.0, doc="S97's moving baseline; 0: none")
    elitism: int = bounded(3, 0, 10_000, doc="fitness from 20 episodes is noisy")
    max_rules: int = bounded(64, 1, 64)
    random_rules: int = bounded(16, 1, 64)
    strength_rate: float = bounded(0.05, 0.0, 1.0, doc="S97's psprate is 0.01; 0.05 adapts within a run")
    sd_weight: float = bounded(0.1, 0.0, 10.0, doc="S97: strength = m - 0.1 sd")
    bid_bias: float = bounded(float("inf"), 0.0, inf=True, doc="inf: the strongest wins [G91]")
    strength_conflict: bool = True
    activity_rate: float = bounded(0.5, 0.0, 1.0)
    initial: Shares = Shares()
    restart: RestartConfig = RestartConfig()
    operators: OperatorConfig = OperatorConfig()
    robust: RobustConfig = RobustConfig()
    hypothesis_every: int = bounded(10, 1, 100_000, doc="the paper: 10")
    hypothesis_top: float = bounded(0.2, 0.0, 1.0, doc="the paper: top 20%")
    hypothesis_episodes: int = bounded(100, 1, 100_000, doc="the paper: 100")
    adopt_episodes: int = bounded(100, 1, 100_000, doc="keep_best's test of a new hypothesis against the best")

    @property
    def decision(self) -> DecisionSettings:
        """The decision maker's settings: every place that plays a strategy uses these."""
        return DecisionSettings(self.sd_weight, self.strength_conflict, self.bid_bias)
