"""The anytime loop: the only place where execution, monitor and learning meet.

Per executed episode: the current strategy plays one episode of the physics world under the
scheduled environment; the monitor (anytime condition only) takes the target samples it saw and
may refit the model and restart learning; the learner runs its share of the learning clock on
the model; a new hypothesis is adopted if it beats the current strategy on the current model,
both scored on the same episodes. Afterwards each block's strategy is tested on fresh physics
episodes under that block's environment.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from agents.decision import RulePolicy, compile_strategies
from agents.defaults import default_strategies
from agents.rules import Strategy, to_dict
from experiments import evaluate as ev
from experiments.learn import new_learner
from experiments.scenario import Scenario
from experiments.seeding import generator
from monitor.drift import GaussianMonitor
from monitor.observe import target_samples
from world.physics import PhysicsWorld
from world.rollout import rollout
from world.task import TargetSpeed, draw_noise

CONDITIONS = ("anytime", "baseline")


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


def run(
    scenario: Scenario,
    condition: str,
    seed: int,
    record: Path | None = None,
    progress: bool = False,
) -> dict:
    """One run of the study; returns its result (JSON-ready) and writes its recording."""
    if condition not in CONDITIONS:
        raise ValueError(f"condition {condition!r}; allowed: {', '.join(CONDITIONS)}")
    t0 = time.perf_counter()
    ac, mc, task = scenario.anytime, scenario.monitor, scenario.world.task
    learner = new_learner(scenario, seed)
    physics = PhysicsWorld(scenario.world.physics)
    exec_rng = generator(seed, "execution")
    adopt_rng = generator(seed, "monitor", 1)
    monitor_on = condition == "anytime"
    speed_mon = GaussianMonitor(learner.target.mean, learner.target.sd, mc.window, mc.alpha, mc.test_every)
    max_turn = task.target_max_turn_deg
    turn_mon = GaussianMonitor(0.0, max_turn / math.sqrt(3.0), mc.window, mc.alpha, mc.test_every)
    by_name = {d.name: d for d in default_strategies()}
    current: Strategy = by_name[ac.initial_strategy].copy()
    strategies: list[Strategy] = [current]  # every strategy ever in use; ids index this list
    cur_id = 0
    per_gen = ac.learning_episodes_per_executed / (learner.config.population * learner.config.episodes)
    clock = 0.0
    log = RunLog()
    blocks: list[int] = []
    for k in range(1, ac.episodes + 1):
        seg = ac.segment(k)
        env = TargetSpeed(seg.mean, seg.sd)
        noise = draw_noise(exec_rng, 1, task.steps)
        policy = RulePolicy(compile_strategies([current], learner.config.sd_weight), np.zeros(1, np.int64), task.steps)
        out = rollout(physics, policy, task, env, noise, trace=True)
        arrays = out.trace.arrays()
        speeds, turns = target_samples(arrays)
        log.payoff.append(float(out.payoff[0]))
        log.strategy_id.append(cur_id)
        log.env.append((seg.mean, seg.sd))
        log.samples.append(speeds)
        if ac.record and (k - 1) % ac.record_every == 0:
            log.traces.append((k, arrays["pos"][:, :, 0, :]))  # (T+1, agent, xy)
        if monitor_on:
            changed = False
            if mc.speed:
                for x in speeds:
                    changed |= speed_mon.update(x).change_detected
            if mc.turn:
                for x in turns:
                    changed |= turn_mon.update(x).change_detected
            if changed:
                new_task = None
                if mc.turn:
                    new_task = replace(learner.task, target_max_turn_deg=min(180.0, turn_mon.sd * math.sqrt(3.0)))
                learner.restart(TargetSpeed(speed_mon.mean, max(speed_mon.sd, 0.0)), task=new_task)
                log.restarts.append({"episode": k, "mean": speed_mon.mean, "sd": speed_mon.sd,
                                     "max_turn_deg": learner.task.target_max_turn_deg})  # fmt: skip
        log.p_mean.append(speed_mon.p_mean)
        log.p_var.append(speed_mon.p_var)
        log.model.append((learner.target.mean, learner.target.sd))
        clock += per_gen
        while clock >= 1.0 - 1e-9:
            clock -= 1.0
            learner.step()
            h = learner.hypothesis
            if h is not None and h.generation == learner.generation - 1:
                noise_a = draw_noise(adopt_rng, ac.adopt_episodes, task.steps)
                pay, _ = learner.play([h.strategy, current], noise_a)
                hyp_score, cur_score = pay.mean(axis=1)
                if hyp_score > cur_score:
                    current = h.strategy.copy()
                    strategies.append(current)
                    cur_id = len(strategies) - 1
                    log.adoptions.append({"episode": k, "generation": learner.generation, "strategy": cur_id,
                                          "hypothesis": float(hyp_score), "current": float(cur_score)})  # fmt: skip
        if k % ac.block == 0 or k == ac.episodes:
            blocks.append(cur_id)
        if progress and k % 100 == 0:
            print(f"  {condition}-seed{seed}: episode {k}/{ac.episodes}, generation {learner.generation}, "
                  f"{len(log.restarts)} restarts, {len(log.adoptions)} adoptions", file=sys.stderr, flush=True)  # fmt: skip
    learn_s = time.perf_counter() - t0
    block_scores, block_env = [], []
    block_world = PhysicsWorld(scenario.world.physics)
    for b, sid in enumerate(blocks):
        first = b * ac.block + 1
        seg = ac.segment(first)
        sc = replace(scenario, world=replace(scenario.world, target=TargetSpeed(seg.mean, seg.sd)))
        noise = draw_noise(generator(seed, "evaluation", b), ac.block_eval_episodes, task.steps)
        block_scores.append(ev.evaluate([strategies[sid]], sc, "physics", ac.block_eval_episodes, seed,
                                        noise=noise, mover=block_world).mean)  # fmt: skip
        block_env.append((seg.mean, seg.sd))
    wall = time.perf_counter() - t0
    result = {
        "condition": condition,
        "seed": seed,
        "blocks": block_scores,
        "block_strategy": blocks,
        "restarts": log.restarts,
        "adoptions": log.adoptions,
        "episode_payoff": log.payoff,
        "generations": learner.generation,
        "learn_s": learn_s,
        "wall_s": wall,
        "strategies": {str(i): to_dict(strategies[i]) for i in sorted(set(blocks))},
    }
    if record is not None:
        t1 = time.perf_counter()
        from experiments.recording import record_run  # noqa: PLC0415

        record_run(record, scenario, result, log, learner.history, block_env)
        result["record_s"] = time.perf_counter() - t1
        result["wall_s"] = time.perf_counter() - t0
    return result
