"""The anytime loop: the only place where the execution system and the learning system meet.

Per executed episode the execution system plays the current strategy in the physics world under
the scheduled environment and runs its monitors (the anytime condition only); a restart notice
goes to the learner; the learning clock grants the learner its generations on the model; each new
hypothesis is offered to the execution system's adoption rule. Afterwards each block's strategy is
scored on fresh physics episodes under that block's environment (once per strategy and segment, unless
``anytime.rescore_repeats``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from ...agents.defaults import default_strategies
from ...agents.rules import to_dict
from ...learning.samuel import Learner
from ...monitor.model_monitor import ModelMonitor
from ...monitor.speed import SpeedMonitor
from ...world.params import TargetSpeed
from ...world.physics import PhysicsWorld
from ...world.task import draw_noise
from ..config.anytime import CONDITIONS
from ..config.scenario import Scenario
from ..runtime import evaluate as ev
from ..runtime.build import new_learner
from ..runtime.seeding import generator
from .clock import LearningClock
from .execution import ExecutionSystem
from .recording import record_run

PLAY_AHEAD = 10  # executed episodes played per physics batch while the strategy holds (results do not depend on it)


def run(
    scenario: Scenario,
    condition: str,
    seed: int,
    record: Path | None = None,
    progress: Callable[[int], None] | None = None,
    threads: int = 1,
) -> dict:
    """One run of the study; returns its result (JSON-ready) and writes its recording.
    ``progress(k)`` is called after executed episode ``k``; ``threads`` play the learner's model episodes
    (the result does not depend on it)."""
    if condition not in CONDITIONS:
        raise ValueError(f"condition {condition!r}; allowed: {', '.join(CONDITIONS)}")
    t0 = time.perf_counter()
    learner = new_learner(scenario, seed)
    learner.threads = threads
    system, model_monitor = _execution_system(scenario, condition, seed, learner)
    blocks = _execute(scenario, system, learner, progress)
    learn_s = time.perf_counter() - t0
    block_scores, scored_at = score_blocks(scenario, system, blocks, seed)
    log = system.log
    result = {
        "condition": condition,
        "seed": seed,
        "blocks": block_scores,
        "block_strategy": blocks,
        "block_scored_at": scored_at,
        "restarts": [dataclasses.asdict(e) for e in log.restarts],  # the run record: plain data, written as it is
        "adoptions": [dataclasses.asdict(e) for e in log.adoptions],
        "model_fits": [dataclasses.asdict(f) for f in log.model_fits],
        "disagreements": log.disagreements,
        "performance_checks": [dataclasses.asdict(e) for e in log.performance],
        "refinements": [dataclasses.asdict(e) for e in log.refinements],
        "model_check_s": model_monitor.seconds if model_monitor is not None else 0.0,
        "episode_payoff": log.payoff,
        "generations": learner.state.generation,
        "learn_s": learn_s,
        "wall_s": time.perf_counter() - t0,
        "strategies": {str(i): to_dict(system.strategies[i]) for i in sorted(set(blocks))},
    }
    if record is not None:
        t1 = time.perf_counter()
        record_run(record, scenario, result, log, learner.state.history)
        result["record_s"] = time.perf_counter() - t1
        result["wall_s"] = time.perf_counter() - t0
    return result


def _execution_system(
    scenario: Scenario, condition: str, seed: int, learner: Learner
) -> tuple[ExecutionSystem, ModelMonitor | None]:
    """The execution system of ``condition``: its monitors (none for the baseline), and its streams of the run's seed."""
    ac, task = scenario.anytime, scenario.world.task
    monitor = SpeedMonitor(scenario.monitor, learner.target, task) if condition != "baseline" else None
    model_monitor = None
    if condition == "anytime_model":
        model_monitor = ModelMonitor(scenario.monitor.model, scenario.diagnosis, task, learner.model,
                                     scenario.learning.decision, generator(seed, "monitor", 3))  # fmt: skip
    initial = {d.name: d for d in default_strategies()}[ac.initial_strategy].copy()
    system = ExecutionSystem(scenario, initial, learner, generator(seed, "execution"), generator(seed, "monitor", 1),
                             monitor, model_monitor, generator(seed, "monitor", 2), generator(seed, "observation", 1))  # fmt: skip
    return system, model_monitor


def _execute(scenario: Scenario, system: ExecutionSystem, learner: Learner, progress: Callable[[int], None] | None) -> list[int]:
    """The executed episodes, the learner granted its generations after each; the strategy in use at each block's end."""
    ac, task = scenario.anytime, scenario.world.task
    clock = LearningClock(ac.learning_episodes_per_executed, learner.config.population * learner.config.episodes)
    blocks: list[int] = []
    for k in range(1, ac.episodes + 1):
        seg = ac.segment(k)
        ahead = min(PLAY_AHEAD, seg.last - k + 1)
        obs = system.execute(k, TargetSpeed(seg.mean, seg.sd), seg.effects, seg.task(task), ahead)
        notice = system.check(obs)
        if notice is not None:
            learner.restart(notice.target, model=notice.model, task=notice.task)
        system.note_model()
        for _ in range(clock.tick()):
            learner.step()
            h = learner.state.hypothesis
            if h is not None and h.generation == learner.state.generation - 1:  # extracted in this generation
                system.consider(h, k)
        system.log.generation.append(learner.state.generation)
        if k % ac.block == 0 or k == ac.episodes:
            blocks.append(system.current_id)
        if progress is not None:
            progress(k)
    return blocks


def score_blocks(scenario: Scenario, system: ExecutionSystem, blocks: list[int], seed: int) -> tuple[list[float], list[int]]:
    """Each block's strategy on fresh physics episodes under the block's environment, and the block whose
    episodes gave each score. A strategy that already scored an earlier block of the same segment keeps that
    score (same strategy, same setting) unless ``anytime.rescore_repeats``."""
    ac, task = scenario.anytime, scenario.world.task
    scores: list[float] = []
    scored_at: list[int] = []
    first: dict[tuple[int, int], int] = {}  # (strategy, segment's first episode) -> the block that scored it
    worlds: dict = {}
    for b, sid in enumerate(blocks):
        seg = ac.segment(b * ac.block + 1)
        at = b if ac.rescore_repeats else first.setdefault((sid, seg.first), b)
        if at != b:
            scores.append(scores[at])
            scored_at.append(at)
            continue
        effects = scenario.world.physics.effects if seg.effects is None else seg.effects
        phys = replace(scenario.world.physics, effects=effects)
        sc = replace(scenario, world=replace(scenario.world, target=TargetSpeed(seg.mean, seg.sd), physics=phys,
                                             task=seg.task(task)))  # fmt: skip
        noise = draw_noise(generator(seed, "evaluation", b), ac.block_eval_episodes, task.steps)
        scores.append(ev.evaluate([system.strategies[sid]], sc, "physics", ac.block_eval_episodes, seed, noise=noise,
                                  mover=_world(worlds, phys)).mean)  # fmt: skip
        scored_at.append(b)
    return scores, scored_at


def _world(cache: dict, physics: object) -> PhysicsWorld:
    """One physics world per setting, reused across blocks (building the space is the slow part)."""
    if physics not in cache:
        cache[physics] = PhysicsWorld(physics)
    return cache[physics]
