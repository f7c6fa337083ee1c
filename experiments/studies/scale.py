"""``anytime bench --scale``: how wall time and memory grow with the study, the generation and the batch.

Every configuration runs in a fresh Python process, so its peak memory is its own: ``main_mb`` is the
peak resident set of that process, ``worker_mb`` the largest of the processes it started (pool or
Dask workers; 0 when it started none). Times are one run each (the study) or medians (the rest).
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STUDY = [(seeds, workers, ex) for ex in ("local", "dask") for seeds in (1, 5, 20) for workers in (1, 2)]
GENERATION = [(pop, eps, rules) for pop in (50, 200) for eps in (20, 100) for rules in (16, 64, 256)]
PHYSICS = [100, 1000, 10000]


def _peak_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # kilobytes on Linux


def _study(seeds: int, workers: int, executor: str) -> dict:
    from ..config.scenario import load
    from .lesion import quick, run_study

    with tempfile.TemporaryDirectory(prefix="anytime-scale-") as tmp:
        t0 = time.perf_counter()
        run_study(quick(load("table1")), Path(tmp) / "study", seeds=seeds, workers=workers, executor=executor, progress=False)
        return {"wall_s": time.perf_counter() - t0}


def _generation(population: int, episodes: int, rules: int) -> dict:
    import dataclasses

    from ...agents.rules import MAX_RULES
    from ...learning.config import Shares
    from ...learning.samuel import Learner
    from ..config.scenario import load
    from ..runtime.seeding import generator

    if rules > MAX_RULES:
        return {"skipped": f"a strategy holds at most {MAX_RULES} rules (one bit each in the decision maker's masks)"}
    sc = load("normal")
    lc = dataclasses.replace(sc.learning, population=population, episodes=episodes, random_rules=rules,
                             max_rules=MAX_RULES, initial=Shares(default=0.0, random=1.0))  # fmt: skip
    learner = Learner(lc, sc.world.task, sc.world.target, sc.world.model, generator(0, "learner"))
    learner.step()  # compiles and warms up
    times = []
    for _ in range(9):
        t0 = time.perf_counter()
        learner.step()
        times.append(time.perf_counter() - t0)
    return {"generation_s": float(np.median(times)), "rules_mean": float(np.mean([len(s) for s in learner.state.population]))}


def _physics(batch: int) -> dict:
    from ...agents.defaults import default_strategies
    from ...world.physics import PhysicsWorld
    from ...world.rollout import rollout
    from ...world.task import draw_noise
    from ..config.scenario import load
    from ..runtime.build import decision_maker
    from ..runtime.seeding import generator

    sc = load("normal")
    task = sc.world.task
    world = PhysicsWorld(sc.world.physics)
    dm = decision_maker(sc, default_strategies()[:1])
    noise = draw_noise(generator(1, "episodes"), batch, task.steps)
    times = []
    for _ in range(4 if batch < 10000 else 2):
        t0 = time.perf_counter()
        rollout(world, dm.policy(np.zeros(batch, np.int64), task.steps), task, sc.world.target, noise)
        times.append(time.perf_counter() - t0)
    s = float(np.median(times[1:]))  # the first builds the space
    return {"batch_s": s, "agent_steps_per_s": batch * task.steps / s}


KINDS = {"study": _study, "generation": _generation, "physics": _physics}


def child(kind: str, args: list) -> None:
    """Entry point of the fresh process: one measurement as a JSON line on stdout."""
    out = KINDS[kind](*args)
    out |= {"main_mb": _peak_mb(resource.RUSAGE_SELF), "worker_mb": _peak_mb(resource.RUSAGE_CHILDREN)}
    print(json.dumps(out))


def measure(kind: str, *args: object) -> dict:
    code = f"from anytime_learning.experiments.studies.scale import child; child({kind!r}, {list(args)!r})"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return {"error": (done.stderr.strip().splitlines() or ["failed"])[-1][:300]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def scale(progress: bool = True) -> dict:
    """Every configuration of the three tables, one process each."""

    def run(kind: str, *args: object) -> dict:
        r = {"args": list(args), **measure(kind, *args)}
        if progress:
            print(f"{kind} {args}: {r}", file=sys.stderr, flush=True)
        return r

    return {
        "study": [run("study", *a) for a in STUDY],
        "generation": [run("generation", *a) for a in GENERATION],
        "physics": [run("physics", b) for b in PHYSICS],
    }


def markdown(res: dict) -> str:
    """The three tables, as the README shows them."""
    lines = [
        "| study (`--quick` Table 1) | seeds | workers | wall s | main MB | per worker MB |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in res["study"]:
        s, w, ex = r["args"]
        lines.append(f"| {ex} | {s} | {w} | {_f(r, 'wall_s')} | {_f(r, 'main_mb', 0)} | {_f(r, 'worker_mb', 0)} |")
    lines += ["", "| one generation | population | episodes | rules | ms | MB |", "| --- | --- | --- | --- | --- | --- |"]
    for r in res["generation"]:
        p, e, n = r["args"]
        ms = "skipped: " + r["skipped"] if "skipped" in r else _f(r, "generation_s", 1, 1000.0)
        lines.append(f"| | {p} | {e} | {n} | {ms} | {_f(r, 'main_mb', 0) if 'skipped' not in r else ''} |")
    lines += ["", "| physics batch | episodes | s | agent-steps/s | MB |", "| --- | --- | --- | --- | --- |"]
    for r in res["physics"]:
        lines.append(f"| | {r['args'][0]} | {_f(r, 'batch_s', 2)} | {_f(r, 'agent_steps_per_s', 0)} | {_f(r, 'main_mb', 0)} |")
    return "\n".join(lines) + "\n"


def _f(r: dict, k: str, digits: int = 1, times: float = 1.0) -> str:
    if "error" in r:
        return "error: " + r["error"]
    return f"{r[k] * times:,.{digits}f}"
