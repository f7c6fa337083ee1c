"""The scenario: one YAML file that configures a whole run."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from experiments.anytime_config import AnytimeConfig, MonitorConfig
from experiments.config import ConfigError, build, read_yaml, to_dict
from learning.config import LearnerConfig
from world.model import ModelParams
from world.physics import PhysicsParams
from world.task import TargetSpeed, TaskParams

SCENARIOS = Path(__file__).parent / "scenarios"


@dataclass(frozen=True)
class WorldConfig:
    task: TaskParams = TaskParams()
    target: TargetSpeed = TargetSpeed()
    physics: PhysicsParams = PhysicsParams()
    model: ModelParams = ModelParams()


@dataclass(frozen=True)
class EvaluationConfig:
    episodes: int = field(default=1000, metadata={"min": 1, "max": 10_000_000})
    batch: int = field(default=1000, metadata={"min": 1, "max": 100_000, "doc": "episodes stepped together"})


@dataclass(frozen=True)
class Scenario:
    name: str = "scenario"
    seed: int = field(default=0, metadata={"min": 0})
    world: WorldConfig = WorldConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
    learning: LearnerConfig = LearnerConfig()
    monitor: MonitorConfig = MonitorConfig()
    anytime: AnytimeConfig = AnytimeConfig()


def resolve(name: str | Path) -> Path:
    """A path, or the name of a shipped scenario (``normal`` = ``scenarios/normal.yaml``)."""
    p = Path(name)
    if p.exists() or p.suffix:
        return p
    shipped = SCENARIOS / f"{name}.yaml"
    return shipped if shipped.exists() else p


def load(path: str | Path) -> Scenario:
    path = resolve(path)
    data = read_yaml(path)
    scenario = build(Scenario, data, str(path))
    t = scenario.world.task
    if t.placement_min > t.placement_max:
        raise ConfigError(f"{path}: world.task.placement_min: must not exceed placement_max ({t.placement_max})")
    why = scenario.anytime.check()
    if why:
        raise ConfigError(f"{path}: anytime.schedule: {why}")
    return scenario


def dump(scenario: Scenario) -> str:
    return yaml.safe_dump(to_dict(scenario), sort_keys=False)
