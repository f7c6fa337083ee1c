"""The scenario: one YAML file that configures a whole run.

A scenario may start from another with ``extends: NAME`` (a shipped scenario's name, or a path
relative to the file) and state only what differs: mappings merge key by key, anything else
(numbers, lists such as a schedule) replaces the base's value. The dataclass defaults are the
normal case, ``scenarios/normal.yaml``; a test keeps the two equal.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ...learning.config import LearnerConfig
from ...monitor.config import DiagnosisConfig, MonitorConfig, heldout_needed
from ...world.fields import bounded
from ...world.params import ModelParams, Obstacles, PhysicsParams, TargetSpeed, TaskParams
from .anytime import AnytimeConfig
from .schema import ConfigError, build, read_yaml, short, to_dict

SCENARIOS = Path(__file__).parent.parent / "scenarios"
MAX_EXTENDS = 8


@dataclass(frozen=True)
class WorldConfig:
    task: TaskParams = TaskParams()
    target: TargetSpeed = TargetSpeed()
    physics: PhysicsParams = PhysicsParams()
    model: ModelParams = ModelParams()


@dataclass(frozen=True)
class EvaluationConfig:
    episodes: int = bounded(1000, 1, 10_000_000)
    batch: int = bounded(1000, 1, 100_000, doc="episodes stepped together")


@dataclass(frozen=True)
class Scenario:
    name: str = "normal"
    seed: int = bounded(0, 0, 2**63 - 1)
    world: WorldConfig = WorldConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
    learning: LearnerConfig = LearnerConfig()
    monitor: MonitorConfig = MonitorConfig()
    diagnosis: DiagnosisConfig = DiagnosisConfig()
    anytime: AnytimeConfig | None = None  # only scenarios for ``anytime run`` have one


def resolve(name: str | Path) -> Path:
    """A path, or the name of a shipped scenario (``normal`` = ``scenarios/normal.yaml``)."""
    p = Path(name)
    if p.exists() or p.suffix or len(p.parts) > 1:
        return p
    shipped = SCENARIOS / f"{name}.yaml"
    return shipped if shipped.exists() else p


def merge(base: Any, over: Any) -> Any:
    """``over`` on top of ``base``: mappings merge key by key, anything else replaces."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = merge(base[k], v) if k in base else v
        return out
    return over


def read(path: Path, chain: tuple[Path, ...] = ()) -> dict:
    """The scenario's mapping with every ``extends`` resolved."""
    data = read_yaml(path)
    if data is None:
        raise ConfigError(f"{path}: <top>: empty scenario; start from a shipped one with 'extends: normal'")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: <top>: expected a mapping of sections (world, learning, monitor, anytime, ...)")
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise ConfigError(f"{path}: extends: expected the name of a shipped scenario or a path")
    try:  # a NUL byte or an over-long name is refused by the OS calls themselves
        base = resolve(parent) if resolve(parent).exists() else path.parent / parent
        looped = base.resolve() in chain
        found = base.exists()
    except (OSError, ValueError):
        raise ConfigError(f"{path}: extends: {short(parent)} is not a usable path; allowed: a path or one of "
                          f"{', '.join(shipped())}") from None  # fmt: skip
    if looped or len(chain) >= MAX_EXTENDS:
        raise ConfigError(f"{path}: extends: {short(parent)} forms a cycle or a chain over {MAX_EXTENDS} long")
    if not found:
        raise ConfigError(f"{path}: extends: no scenario {short(parent)}; allowed: a path or one of {', '.join(shipped())}")
    return merge(read(base, (*chain, path.resolve())), data)


def shipped() -> list[str]:
    return sorted(p.stem for p in SCENARIOS.glob("*.yaml"))


def _room(obstacles: Obstacles, near: float, far: float) -> str | None:
    """``world.obstacles.room``, imported only for a scenario with obstacles: it probes a Pymunk space."""
    from ...world.obstacles import room

    return room(obstacles, near, far)


def load(path: str | Path) -> Scenario:
    path = resolve(path)
    scenario = build(Scenario, read(path), str(path))
    t = scenario.world.task
    if t.placement_min > t.placement_max:
        raise ConfigError(f"{path}: world.task.placement_min: must not exceed placement_max ({t.placement_max})")
    ph = scenario.world.physics
    fastest = max(t.flee_speed, t.tracker_max_speed) * 1.5  # the boats' top speeds, with margin for a current
    if ph.obstacles.any and (why := ph.obstacles.check_speed(fastest, ph.substeps)):
        raise ConfigError(f"{path}: world.physics.obstacles.{why}")
    if ph.obstacles.any and (why := _room(ph.obstacles, t.placement_min, t.placement_max)):
        raise ConfigError(f"{path}: world.physics.obstacles: {why}")
    if scenario.anytime is not None and (why := scenario.anytime.check()):
        raise ConfigError(f"{path}: anytime.{why}")
    check_model_monitor(scenario, path)
    if (every := scenario.monitor.observation.pose_every) > t.steps:
        raise ConfigError(f"{path}: monitor.observation.pose_every: {every} steps is more than an episode's "
                          f"{t.steps}; the record would hold one pose per episode, and no motion to judge")  # fmt: skip
    lc = scenario.learning
    if lc.elitism >= lc.population:
        raise ConfigError(f"{path}: learning.elitism: {lc.elitism} must be less than learning.population "
                          f"({lc.population}); with no place left for offspring nothing is learned")  # fmt: skip
    if lc.robust.models > lc.episodes:
        raise ConfigError(f"{path}: learning.robust.models: {lc.robust.models} must be at most learning.episodes "
                          f"({lc.episodes}); each generation's episodes are dealt out to the models in turn")  # fmt: skip
    return scenario


def check_model_monitor(scenario: Scenario, path: str | Path) -> None:
    """With the ``anytime_model`` condition, the model monitor's episode counts must let the diagnosis's
    tests decide (see ``monitor.diagnosis.decidability``): it fits on half its episodes and judges on the other."""
    mm, dc = scenario.monitor.model, scenario.diagnosis
    if scenario.anytime is None or "anytime_model" not in scenario.anytime.conditions:
        return
    need = 2 * heldout_needed(len(mm.candidates), dc.alpha)
    for key in ("min_episodes", "calibrate_after", "window"):
        n = getattr(mm, key)
        if (n or key != "calibrate_after") and n < need:
            raise ConfigError(f"{path}: monitor.model.{key}: {n} episodes are too few for the diagnosis's tests "
                              f"({len(mm.candidates)} candidates at alpha {dc.alpha:g} need {need} or more)")  # fmt: skip


def require_anytime(scenario: Scenario, path: str | Path) -> AnytimeConfig:
    """The ``anytime:`` section, or a one-line error for commands that need it."""
    if scenario.anytime is None:
        raise ConfigError(f"{resolve(path)}: anytime: missing section; this command needs a schedule "
                          f"(see {SCENARIOS / 'table1.yaml'}, or start with 'extends: table1')")  # fmt: skip
    return scenario.anytime


def dump(scenario: Scenario) -> str:
    return yaml.safe_dump(to_dict(scenario), sort_keys=False)


def config_hash(scenario: Scenario, *extra: object) -> str:
    """A short fingerprint of the resolved scenario (and e.g. a seed): results and states carry it,
    and are reused only under the same one."""
    return hashlib.sha256((dump(scenario) + "|" + "|".join(map(str, extra))).encode()).hexdigest()[:16]
