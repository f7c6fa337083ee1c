"""The Python API: what the ``anytime`` command does, as functions (``import anytime_learning as al``).

Each function takes a scenario (a ``Scenario`` from :func:`load_scenario`, a shipped scenario's name or a
YAML path) and answers with typed results; none of them prints. They are the command's own code paths, so a
seed gives the same numbers here as on the command line.

>>> import anytime_learning as al
>>> sc = al.load_scenario("normal")
>>> r = al.learn(sc, generations=3, seed=1, model="plain", score_episodes=50)
>>> 0.0 <= r.physics_score <= 1.0, r.learner.generation
(True, 3)
>>> scores = al.evaluate(al.default_strategies(), sc, world="model", episodes=50, seed=0)
>>> len(scores.per_strategy())
3
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from ..agents.defaults import default_strategies
from ..agents.rules import Strategy
from .config.scenario import Scenario, load
from .runtime.evaluate import Evaluation
from .runtime.evaluate import evaluate as _evaluate_in
from .runtime.files import claim
from .runtime.owner import learn_owner, owner
from .studies.learn import LearnResult, with_model
from .studies.learn import learn as _learn_for

__all__ = ["default_strategies", "diagnose", "evaluate", "learn", "load_scenario", "run_study"]


def load_scenario(name: str | Path) -> Scenario:
    """A scenario: a shipped one's name (``normal``, ``table1``, ...) or a YAML file (``extends:`` allowed).
    Bad input raises ``ConfigError`` naming the file, the key and the allowed values."""
    return load(name)


def _scenario(scenario: Scenario | str | Path) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise TypeError(f"scenario: {type(scenario).__name__}; allowed: a Scenario (load_scenario), a shipped "
                        "scenario's name or a YAML path")  # fmt: skip
    return load(scenario)


def learn(
    scenario: Scenario | str | Path,
    generations: int = 100,
    seed: int | None = None,
    model: str = "calibrate",
    out: str | Path | None = None,
    resume: bool = False,
    calibration_episodes: int | None = None,
    score_episodes: int = 1000,
    threads: int = 1,
    checkpoint_every: int = 10,
    force: bool = False,
) -> LearnResult:
    """SAMUEL on the kinematic model, as ``anytime learn``: ``model`` is ``calibrate`` (fitted to logged physics
    episodes, then refitted on the learned strategy's own), ``plain`` or a ``model.yaml`` path; ``seed`` defaults
    to the scenario's. The result holds the learner, the answer (``.best``, a strategy) and its model and
    physics scores. ``out`` is claimed as the command claims it (``force`` as ``--force``)."""
    sc = _scenario(scenario)
    seed = sc.seed if seed is None else seed
    _check(generations=(generations, 1), score_episodes=(score_episodes, 1), threads=(threads, 1), seed=(seed, 0),
           checkpoint_every=(checkpoint_every, 0), calibration_episodes=(calibration_episodes, 1))  # fmt: skip
    if not isinstance(model, (str, Path)):
        raise TypeError(f"model: {model!r}; allowed: 'calibrate', 'plain' or a model.yaml path")
    model = str(model)
    with claim(Path(out), force, learn_owner(sc, seed, model, calibration_episodes)) if out else contextlib.nullcontext():
        sc, info, calibration = with_model(sc, model, calibration_episodes, seed)
        return _learn_for(sc, generations, seed, Path(out) if out else None, resume=resume, score_episodes=score_episodes,
                          checkpoint_every=checkpoint_every, info={"learned_on": info}, threads=threads,
                          calibration=calibration)  # fmt: skip


def evaluate(
    strategies: list[Strategy],
    scenario: Scenario | str | Path,
    world: str = "physics",
    episodes: int | None = None,
    seed: int | None = None,
) -> Evaluation:
    """Every strategy on the same episodes of ``world`` (``physics`` or ``model``), as ``anytime evaluate``:
    ``episodes`` and ``seed`` default to the scenario's. ``.mean``, ``.per_strategy()`` (mean and standard error
    each) and the ``.payoffs`` array."""
    if world not in ("physics", "model"):
        raise ValueError(f"world: {world!r}; allowed: physics, model")
    strategies = list(strategies)
    if not strategies or not all(isinstance(s, Strategy) for s in strategies):
        raise TypeError("strategies: expected a non-empty list of Strategy (default_strategies(), a learned .best)")
    _check(episodes=(episodes, 1), seed=(seed, 0))
    sc = _scenario(scenario)
    n = sc.evaluation.episodes if episodes is None else episodes
    return _evaluate_in(strategies, sc, world, n, sc.seed if seed is None else seed)


def diagnose(scenario: Scenario | str | Path, model: str | Path | None = None, episodes: int | None = None,
             seed: int | None = None) -> dict:  # fmt: skip
    """Where the gap between the physics world and the model lies, as ``anytime diagnose`` (without its files;
    ``seed`` defaults to the scenario's): ``["verdict"]`` is a :class:`monitor.verdict.Verdict`, with the effects,
    their fitted parameters and intervals, and what remains; the rest is ``diagnosis.json``'s other parts."""
    from .studies.diagnose import load_model, run_diagnosis  # matplotlib and Rerun: only when diagnosing

    _check(episodes=(episodes, 8), seed=(seed, 0))
    sc = _scenario(scenario)
    seed = sc.seed if seed is None else seed
    result, _, _ = run_diagnosis(sc, load_model(None if model is None else str(model)), episodes, seed)
    return result


def run_study(scenario: Scenario | str | Path, out: str | Path, seeds: int | None = None, workers: int = 2,
              force: bool = False) -> dict:  # fmt: skip
    """The lesion study of an ``anytime:`` scenario into ``out`` (claimed as ``anytime run`` claims it), resuming
    the runs already there; answers with what ``results.json`` holds."""
    from .config.scenario import require_anytime
    from .studies.lesion import run_study as _run

    _check(seeds=(seeds, 1), workers=(workers, 1))
    sc = _scenario(scenario)
    require_anytime(sc, str(scenario) if not isinstance(scenario, Scenario) else sc.name)
    with claim(Path(out), force, owner("run", sc)):
        return _run(sc, Path(out), seeds=seeds, workers=workers, progress=False)


def _check(**given: tuple[object, int]) -> None:
    """Each ``name=(value, least)``: a whole number of at least ``least`` (None: the default), else a ``ValueError``
    naming it (a ``TypeError`` for another type), before anything deep fails on it."""
    import numbers

    for name, (v, least) in given.items():
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, numbers.Integral):
            raise TypeError(f"{name}: {v!r}; allowed: a whole number of at least {least}")
        if v < least or (name == "threads" and v > (os.cpu_count() or 1)):
            top = f" and at most {os.cpu_count() or 1} (the cores)" if name == "threads" else ""
            raise ValueError(f"{name}: {v}; allowed: a whole number of at least {least}{top}")
