"""``anytime learn``: SAMUEL on the model for N generations, with its outputs."""

from __future__ import annotations

import csv
import dataclasses
import io
import time
from dataclasses import dataclass
from pathlib import Path

from ...agents.rules import Strategy, dump
from ...learning import state
from ...learning.samuel import Learner
from ...monitor.config import CALIBRATION_EPISODES
from ..config.scenario import Scenario, config_hash
from ..config.scenario import dump as dump_scenario
from ..config.schema import ConfigError
from ..runtime import evaluate as ev
from ..runtime.build import new_learner
from ..runtime.files import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..runtime.owner import require_file_or_name
from ..runtime.progress import bar
from ..runtime.recording import record_curves
from .calibration import Calibration
from .diagnose import load_model

CURVE_KEYS = ("generation", "epoch", "best", "mean", "hypothesis", "rules")


@dataclass
class LearnResult:
    learner: Learner
    best: Strategy  # the answer: the best hypothesis by the adoption rule (what best.yaml holds)
    model_score: float
    physics_score: float
    wall_s: float
    learn_s: float = 0.0  # in generations only (no scoring, no files)


MODELS = ("calibrate", "plain")


def with_model(
    scenario: Scenario, spec: str, episodes: int | None = None, seed: int = 0
) -> tuple[Scenario, dict, Calibration | None]:
    """The scenario with the model the learner trains on: ``calibrate`` (the scenario's model fitted to
    logged physics episodes by the gap diagnosis, then refitted as the learner goes: see ``calibration``),
    ``plain`` (the scenario's model as it is) or a MODEL.yaml file (``world.model`` form, as ``anytime
    diagnose`` writes it). The calibration, if any, is what ``learn`` refits with."""
    if spec == "plain":
        return scenario, {"model": "plain"}, None
    if spec == "physics":
        raise ConfigError("--model physics: only for anytime peer (its ceiling race); allowed here: calibrate, plain "
                          "or MODEL.yaml")  # fmt: skip
    cal = None
    if spec == "calibrate":
        cal = Calibration(scenario, CALIBRATION_EPISODES if episodes is None else episodes, seed)
        model, info = cal.model, cal.info()
    else:
        require_file_or_name("--model", spec, "calibrate, plain or MODEL.yaml")
        model, info = load_model(spec), {"model": spec}
    return dataclasses.replace(scenario, world=dataclasses.replace(scenario.world, model=model)), info, cal


def advance(learner: Learner) -> dict:
    """One generation, then the adoption rule on a hypothesis it extracted: a learner run alone always
    holds its best answer so far in ``learner.state.best``."""
    rec = learner.step()
    if learner.state.hypothesis is not None and learner.state.hypothesis.generation == learner.state.generation - 1:
        learner.keep_best(learner.config.adopt_episodes)
    return rec


def learn(
    scenario: Scenario,
    generations: int,
    seed: int,
    out: Path | None = None,
    resume: bool = False,
    checkpoint_every: int = 0,
    progress: bool = False,
    score_episodes: int = 1000,
    learner: Learner | None = None,
    info: dict | None = None,
    threads: int = 1,
    calibration: Calibration | None = None,
) -> LearnResult:
    """Run (or continue: from ``OUT/state.npz`` with ``resume``, or a given ``learner``) to ``generations``
    generations, refitting the model with ``calibration`` when it is due; score the final hypothesis in both
    worlds (the model: the one learned on last)."""
    t0 = time.perf_counter()
    sfile = out / "state.npz" if out else None
    rfile = out / "refits.json" if out else None
    tag = config_hash(scenario, seed)
    learner = _start(scenario, seed, tag, sfile, rfile, resume, learner, calibration)
    if learner.state.generation > generations:  # it cannot go back: say so rather than answer from further on
        raise ConfigError(f"--generations: {generations}, but the state resumed from {sfile} is at generation "
                          f"{learner.state.generation}; allowed: {learner.state.generation} or more")  # fmt: skip
    if out:
        write_text_atomic(out / "config.yaml", dump_scenario(scenario))
    learner.threads = threads
    learn_s = _generations(learner, generations, seed, tag, sfile, rfile, checkpoint_every, progress, calibration)
    # the state as the generations left it, before the answer is drawn from it: a run resumed from it to more
    # generations is the run made to those generations at once (the final extraction draws from the learner's stream)
    saved = state.dumps(learner, tag) if sfile is not None else None
    learner.extract_hypothesis()
    best = learner.keep_best(learner.config.adopt_episodes).strategy.copy()
    best.name = best.name or "learned"
    learned_on = dataclasses.replace(scenario, world=dataclasses.replace(scenario.world, model=learner.model))
    model = ev.evaluate([best], learned_on, "model", score_episodes, seed).mean
    physics = ev.evaluate([best], scenario, "physics", score_episodes, seed).mean
    wall = time.perf_counter() - t0
    if out:
        _write(out, sfile, saved, learned_on, best, learner, seed, (model, physics, wall), info, calibration)
    return LearnResult(learner, best, model, physics, wall, learn_s)


def _start(scenario: Scenario, seed: int, tag: str, sfile: Path | None, rfile: Path | None, resume: bool,
           learner: Learner | None, calibration: Calibration | None) -> Learner:  # fmt: skip
    """The learner to run: the one given, else the saved state's (with ``resume``, and the calibration's refits
    restored to it), else a new one."""
    if learner is None and resume and sfile is not None and sfile.exists():
        w = scenario.world
        learner = state.load(sfile, scenario.learning, w.task, w.model, tag)
        if calibration is not None:
            calibration.restore(rfile, learner.state.generation, seed, tag)  # type: ignore[arg-type]
            learner.use_model(calibration.model)
    if learner is None:
        learner = new_learner(scenario, seed)
    return learner


def _generations(learner: Learner, generations: int, seed: int, tag: str, sfile: Path | None, rfile: Path | None,
                 checkpoint_every: int, progress: bool, calibration: Calibration | None) -> float:  # fmt: skip
    """The generations up to ``generations``, the model refitted when due and the state saved every
    ``checkpoint_every``; the seconds spent in generations (the refits left out)."""
    display = bar(max(generations - learner.state.generation, 0), "learn", "generation", progress)
    t_learn, refit_s = time.perf_counter(), 0.0
    while learner.state.generation < generations:
        if calibration is not None and calibration.pending(learner.state.generation):
            # before the next generation, so a saved state is always from before the refit it precedes
            display.set_postfix_str(f"refitting the model on generation {learner.state.generation}'s strategy in physics")
            t_refit = time.perf_counter()
            calibration.refit(learner, learner.config.adopt_episodes, seed)
            if rfile is not None:
                calibration.save(rfile, tag)
            refit_s += time.perf_counter() - t_refit
        rec = advance(learner)
        g = learner.state.generation
        h = rec["hypothesis"]
        display.set_postfix_str(f"best {rec['best']:.3f} mean {rec['mean']:.3f} hypothesis "
                                f"{'-' if h is None else f'{h:.3f}'} rules {rec['rules']:.1f}", refresh=False)  # fmt: skip
        display.update(1)
        if sfile is not None and checkpoint_every and g % checkpoint_every == 0:
            write_bytes_atomic(sfile, state.dumps(learner, tag))
    display.close()
    return time.perf_counter() - t_learn - refit_s  # the refits are in wall_s and in each refit's record


def _write(out: Path, sfile: Path, saved: bytes | None, learned_on: Scenario, best: Strategy, learner: Learner, seed: int,
           scores: tuple[float, float, float], info: dict | None, calibration: Calibration | None) -> None:  # fmt: skip
    """The run's files in ``out``: the state ``saved`` before the answer was drawn, the answer, the curve and the
    summary; ``scores``: the model's, the physics' and the wall time."""
    model, physics, wall = scores
    if calibration is not None:  # the model refitted, learned on last and scored
        write_text_atomic(out / "config.yaml", dump_scenario(learned_on))
    write_bytes_atomic(sfile, saved)
    write_text_atomic(out / "best.yaml", dump(best))
    write_text_atomic(out / "curve.csv", curve_csv(learner.state.history))
    write_json_atomic(
        out / "learn.json",
        {
            "generations": learner.state.generation,
            "seed": seed,
            "model_score": model,
            "physics_score": physics,
            "gap": model - physics,
            "wall_s": wall,
            **(info or {}),
            **({"learned_on": calibration.info()} if calibration else {}),
            "curve": learner.state.history,
        },
    )
    record_curves(out / "learn.rrd", learner.state.history)


def curve_csv(history: list[dict]) -> str:
    ops = sorted({k for r in history for k in r.get("operators", {})})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([*CURVE_KEYS, *ops])
    for r in history:
        w.writerow([r[k] if r[k] is not None else "" for k in CURVE_KEYS] + [r["operators"].get(o, 0) for o in ops])
    return buf.getvalue()
