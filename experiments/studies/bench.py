"""``anytime bench``: throughput of strategy evaluation, the learner's hot loop."""

from __future__ import annotations

import importlib.util
import os
import time
from collections.abc import Callable

import numpy as np

from ...agents.defaults import random_strategy
from ...learning.samuel import Learner
from ...world.model import KinematicModel
from ...world.physics import PhysicsWorld
from ...world.rollout import rollout
from ...world.task import draw_noise
from ..config.scenario import Scenario, load
from ..runtime.build import decision_maker
from ..runtime.seeding import generator


def _timed(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, best) wall time of ``fn`` over ``repeats`` calls, after a warm-up call."""
    fn()  # warm-up (compiles the kernels, builds the space)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def bench(scenario: Scenario | None = None, repeats: int = 10) -> dict[str, float | int]:
    sc = scenario or Scenario()
    task, speed = sc.world.task, sc.world.target
    rng = generator(0, "strategies")
    population = [random_strategy(rng, 64) for _ in range(50)]
    noise = draw_noise(generator(0, "episodes"), 20, task.steps).repeat(50)
    group = np.repeat(np.arange(50), 20)
    model = KinematicModel(sc.world.model)

    def generation() -> None:
        rollout(model, decision_maker(sc, population).policy(group, task.steps), task, speed, noise)

    model_s, model_best = _timed(generation, repeats * 5)
    physics = PhysicsWorld(sc.world.physics)
    one = decision_maker(sc, population[:1])
    noise1 = draw_noise(generator(1, "episodes"), 1000, task.steps)

    def physics_batch() -> None:
        rollout(physics, one.policy(np.zeros(1000, np.int64), task.steps), task, speed, noise1)

    physics_s, physics_best = _timed(physics_batch, repeats)
    chipmunk_s = _timed(lambda: _space_alone(physics, task.steps), repeats)[0]
    rocky = PhysicsWorld(load("obstacles").world.physics)  # the same batch among the shipped rocks and shore
    rocky_s = _timed(lambda: rollout(rocky, one.policy(np.zeros(1000, np.int64), task.steps), task, speed, noise1), repeats)[0]
    learner = Learner(sc.learning, task, speed, sc.world.model, generator(0, "learner"))

    def twenty() -> None:
        for _ in range(20):
            learner.step()

    generation = _timed(twenty, 5)[0] / 20  # median of 5 runs of 20 generations
    env_s = _env_steps(sc, repeats) if importlib.util.find_spec("gymnasium") is not None else None  # the [gym] extra
    steps = 1000 * task.steps
    return {
        "cores": os.cpu_count() or 1,
        "model_generation_eval_s": model_s,
        "model_agent_steps_per_s": steps / model_s,
        "model_agent_steps_per_s_best": steps / model_best,
        "physics_batch_s": physics_s,
        "physics_agent_steps_per_s": steps / physics_s,
        "physics_agent_steps_per_s_best": steps / physics_best,
        "chipmunk_agent_steps_per_s": steps / chipmunk_s,
        "physics_substeps": sc.world.physics.substeps,
        "physics_vehicle": sc.world.physics.vehicle,
        "physics_path": physics.path,  # direct: the compiled sub-steps into Chipmunk's bodies; batch: pymunk.batch
        "physics_obstacles_agent_steps_per_s": steps / rocky_s,
        "physics_obstacles_path": rocky.path,
        "generation_s": generation,
        "hundred_generations_s": 100 * generation,
        "gym_vector_env_steps_per_s": 1000 * task.steps / env_s if env_s else None,
    }


def _space_alone(physics: PhysicsWorld, steps: int) -> None:
    """The same bodies and sub-steps as a physics batch, stepped by ``space.step`` alone: the engine's limit."""
    dt = 1.0 / physics.params.substeps
    for _ in range(steps * physics.params.substeps):
        physics.space.step(dt)


def study_seconds(scenario: Scenario) -> float:
    """Wall seconds of the ``--quick`` Table 1 study (2 conditions x 2 seeds, recordings on), in a scratch folder."""
    import tempfile
    from pathlib import Path

    from .lesion import quick, run_study

    with tempfile.TemporaryDirectory(prefix="anytime-bench-") as tmp:
        return float(run_study(quick(scenario), Path(tmp) / "study", progress=False)["wall_s"])


def diagnosis_seconds(scenario: Scenario, repeats: int = 5) -> dict[str, float | str]:
    """Median and best wall seconds of the scenario's diagnosis of the plain model (``anytime diagnose``'s work: log
    the physics episodes and diagnose them; the pictures and the recording left out), after a warm-up run."""
    from ...world.params import ModelParams
    from .diagnose import run_diagnosis

    median, best = _timed(lambda: run_diagnosis(scenario, ModelParams()), repeats)
    mode = "privileged" if scenario.diagnosis.privileged else "observable"
    return {"diagnosis_s": median, "diagnosis_s_best": best, "diagnosis_mode": mode, "diagnosis_repeats": repeats}


def _env_steps(sc: Scenario, repeats: int) -> float:
    """Median seconds for one episode of 1000 model envs in ``TrackingVecEnv`` with random actions."""
    from ..peer.env import N_ACTIONS, TrackingVecEnv

    env = TrackingVecEnv(sc, "model", 1000)
    env.reset(seed=0)
    actions = generator(0, "episodes", 99).integers(0, N_ACTIONS, (sc.world.task.steps, 1000))

    def episode() -> None:
        for a in actions:
            env.step(a)

    return _timed(episode, repeats)[0]
