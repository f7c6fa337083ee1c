"""Studies of the learner alone: learning curves over seeds, the ablation table, specialisation, and the
ceiling (the learner on its model beside the learner practising in the physics world itself).

``anytime study-learning KIND`` runs one over seeds in worker processes and writes a JSON summary.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...agents.defaults import default_strategies
from ...world.params import TargetSpeed
from ..config.scenario import Scenario
from ..runtime import evaluate as ev
from ..runtime.build import make_world, new_learner
from ..runtime.files import tie_to_parent, write_json_atomic
from ..runtime.progress import bar
from .calibration import Calibration
from .learn import learn

ENVIRONMENTS = {"normal": (250.0, 33.3), "fast": (450.0, 10.0), "slow": (50.0, 16.6)}
ABLATIONS = {  # each against the scenario's settings (the defaults: Lamarckian operators and clustering off)
    "defaults": {},
    "with_lamarckian": {"lamarckian": True},
    "with_clustering": {"clustering": True},
    "no_strength_conflict": {"strength_conflict": False},
}


def at(scenario: Scenario, mean: float, sd: float) -> Scenario:
    return dataclasses.replace(scenario, world=dataclasses.replace(scenario.world, target=TargetSpeed(mean, sd)))


def ablated(scenario: Scenario, name: str) -> Scenario:
    kw = dict(ABLATIONS[name])
    lc = scenario.learning
    if "strength_conflict" in kw:
        lc = dataclasses.replace(lc, strength_conflict=kw.pop("strength_conflict"))
    lc = dataclasses.replace(lc, operators=dataclasses.replace(lc.operators, **kw))
    return dataclasses.replace(scenario, learning=lc)


@dataclass(frozen=True)
class Job:
    """One learner run of a study: learned to each of ``checkpoints`` (ascending) and scored there in both worlds;
    with a ``calibration``, refitted as ``anytime learn`` does; ``in_physics``, practising in the physics world."""

    scenario: Scenario
    seed: int
    checkpoints: list[int]
    calibration: Calibration | None = None
    in_physics: bool = False


def _learn_one(job: Job) -> dict:
    scenario, seed = job.scenario, job.seed
    calibration = copy.deepcopy(job.calibration)  # each seed refits on its own strategies
    marks: dict[int, float] = {}
    physics: dict[int, float] = {}
    seconds: dict[int, float] = {}
    r, spent = None, 0.0
    learner = None
    if job.in_physics:
        learner = new_learner(scenario, seed)
        learner.practise_in(make_world(scenario, "physics"))
    for g in job.checkpoints:
        r = learn(scenario, g, seed, score_episodes=1000, learner=learner if r is None else r.learner, calibration=calibration)
        spent += r.learn_s
        marks[g], physics[g], seconds[g] = r.model_score, r.physics_score, spent
    return {"seed": seed, "model_score": r.model_score, "physics_score": r.physics_score, "at": marks,
            "physics_at": physics, "learn_s_at": seconds, "strategy": r.learner.state.hypothesis.strategy,
            "refits": calibration.refits if calibration else []}  # fmt: skip


def run_many(jobs: list[Job], workers: int, progress: bool = True) -> list[dict]:
    """Every job's result, in the order of ``jobs``; one live display over the runs."""
    out: list[dict | None] = [None] * len(jobs)
    with bar(len(jobs), "runs", "run", progress) as display:
        if workers <= 1:
            for i, j in enumerate(jobs):
                out[i] = _learn_one(j)
                display.update(1)
            return out  # type: ignore[return-value]
        n = min(workers, len(jobs), os.cpu_count() or 1)
        with ProcessPoolExecutor(n, initializer=tie_to_parent, initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(_learn_one, j): i for i, j in enumerate(jobs)}
            for f in as_completed(futures):
                out[futures[f]] = f.result()
                display.update(1)
    return out  # type: ignore[return-value]


def summary(vals: list[float]) -> dict:
    a = np.asarray(vals, float)
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if len(a) > 1 else 0.0, "runs": a.tolist()}


def curve_study(
    scenario: Scenario, seeds: int, generations: list[int], workers: int, calibration: Calibration | None = None
) -> dict:
    """Learning curves over seeds; with a ``calibration``, each seed refits its model as ``anytime learn`` does."""
    res = run_many([Job(scenario, s, sorted(generations), calibration) for s in range(seeds)], workers)
    defaults = ev.evaluate(default_strategies(), scenario, "model", 1000, 0).per_strategy()
    return {
        "defaults_model": {d.name: m for d, (m, _) in zip(default_strategies(), defaults, strict=True)},
        "model_score": {str(g): summary([r["at"][g] for r in res]) for g in sorted(generations)},
        "physics_score_at": {str(g): summary([r["physics_at"][g] for r in res]) for g in sorted(generations)},
        "learn_s_at": {str(g): summary([r["learn_s_at"][g] for r in res]) for g in sorted(generations)},
        "physics_score": summary([r["physics_score"] for r in res]),
        **({"refits": [r["refits"] for r in res]} if calibration else {}),
    }


def ceiling_study(
    scenario: Scenario, seeds: int, generations: list[int], workers: int, calibration: Calibration | None = None
) -> dict:
    """SAMUEL as ``anytime learn`` runs it (on its model: ``scenario``'s, or ``calibration``'s with refits) beside
    SAMUEL practising in the physics world itself, on the same seeds and generations, both scored in physics.
    The difference is what the model costs the learner; what the physics arm lacks is the learner's own limit.
    A diagnosis, not the system: the anytime system never learns in the physics world."""
    checks = sorted(generations)
    jobs = [Job(scenario, s, checks, calibration) for s in range(seeds)]
    jobs += [Job(scenario, s, checks, in_physics=True) for s in range(seeds)]
    res = run_many(jobs, workers)
    arms = {"model": res[:seeds], "physics": res[seeds:]}
    out: dict = {"physics_score_at": {}, "learn_s_at": {}, "model_cost_at": {}}
    for g in map(str, checks):
        at_g = {a: [r["physics_at"][int(g)] for r in rows] for a, rows in arms.items()}
        out["physics_score_at"][g] = {a: summary(v) for a, v in at_g.items()}
        out["learn_s_at"][g] = {a: summary([r["learn_s_at"][int(g)] for r in rows]) for a, rows in arms.items()}
        out["model_cost_at"][g] = summary([p - m for p, m in zip(at_g["physics"], at_g["model"], strict=True)])
    # each arm's strategies scored on its own last model: the model arm's on its last refit, the physics arm's on
    # the scenario's model (with a calibration, its first fit: that arm never refits)
    out["model_score_at"] = {str(g): {a: summary([r["at"][g] for r in rows]) for a, rows in arms.items()} for g in checks}
    if calibration:
        out["refits"] = [r["refits"] for r in arms["model"]]
    return out


def ablation_study(scenario: Scenario, seeds: int, generations: int, workers: int) -> dict:
    jobs = [Job(ablated(scenario, a), s, [generations]) for a in ABLATIONS for s in range(seeds)]
    res = run_many(jobs, workers)
    out = {}
    for k, a in enumerate(ABLATIONS):
        rows = res[k * seeds : (k + 1) * seeds]
        out[a] = {"model_score": summary([r["model_score"] for r in rows]),
                  "physics_score": summary([r["physics_score"] for r in rows])}  # fmt: skip
    return out


def specialisation_study(scenario: Scenario, seeds: int, generations: int, workers: int) -> dict:
    """Learn in each environment; score every learned strategy in every environment, in physics."""
    jobs = [Job(at(scenario, *ENVIRONMENTS[e]), s, [generations]) for e in ENVIRONMENTS for s in range(seeds)]
    res = run_many(jobs, workers)
    learned = {e: [r["strategy"] for r in res[k * seeds : (k + 1) * seeds]] for k, e in enumerate(ENVIRONMENTS)}
    table: dict[str, dict] = {}
    for play, (m, sd) in ENVIRONMENTS.items():
        sc = at(scenario, m, sd)
        table[play] = {}
        for learnt, strategies in learned.items():
            scores = ev.evaluate(strategies, sc, "physics", 1000, 99).per_strategy()
            table[play][learnt] = summary([s for s, _ in scores])
    return {"played_in": table}


def write(out: Path | None, name: str, result: dict) -> None:
    if out:
        write_json_atomic(out / f"{name}.json", result)
