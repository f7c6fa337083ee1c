"""SAMUEL and PPO on the same wall-time budget, scored the same way, then the same change of target.

Each learner runs alone, one after the other, on one core by default (PPO with one torch thread, SAMUEL in
one thread); ``--threads N`` gives both N (torch's threads; SAMUEL's playout of model episodes). Both learn on
the same model (``--model``: ``calibrate``, the default, fits the scenario's model to 30 logged physics
episodes with the gap diagnosis; ``plain``; or a MODEL.yaml; or ``physics``, the ceiling, where both practise in
the physics world itself, as the anytime system never does). The calibration is done once and its seconds
count against each learner's budget: the race is over one wall-time budget per learner, calibration
included. At fixed steps of its own learning time each one's current answer is scored on ``anytime
evaluate``'s episodes in both worlds; scoring is not counted as learning time. After the budget the target
moves (to (450, 10) by default): PPO fine-tunes its policy, SAMUEL restarts as the anytime loop does, each
for ``recover_s`` seconds.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

from ...learning.samuel import Learner
from ...world.params import TargetSpeed
from ..config.scenario import Scenario
from ..runtime import evaluate as ev
from ..runtime.build import make_world, new_learner
from ..studies.learn import advance, with_model
from ..studies.learning import at

LEVELS = (0.75, 0.85, 0.9, 0.95)
RECOVERED_WITHIN = 0.05  # of the phase's final physics score


def score_strategy(strategy: Any, scenario: Scenario, episodes: int, seed: int) -> dict[str, float]:
    return {w: float(ev.evaluate([strategy], scenario, w, episodes, seed).mean) for w in ("model", "physics")}


def answer(learner: Learner) -> Any:
    """What ``anytime learn`` would answer now, without drawing from the learner's generator."""
    h = learner.state.best or learner.state.hypothesis
    return (h.strategy if h is not None else learner.state.population[0]).copy()


def samuel_phase(learner: Learner, scenario: Scenario, budget_s: float, every_s: float, episodes: int, seed: int,
                 start_s: float = 0.0, report: Callable[[dict], None] | None = None) -> list[dict]:  # fmt: skip
    """Generations until ``budget_s`` seconds of learning; the curve of both worlds' scores against learning time.

    ``start_s`` (seconds already spent, e.g. on calibration) counts towards the budget."""
    steps, played = scenario.world.task.steps, learner.episodes_played
    curve: list[dict] = []
    trained, next_eval = start_s, start_s
    while True:
        if trained >= next_eval or trained >= budget_s:
            s = score_strategy(answer(learner), scenario, episodes, seed)
            played_steps = (learner.episodes_played - played) * steps
            row = {"train_s": trained, "timesteps": played_steps, "generation": learner.state.generation, **s}
            curve.append(row)
            if report:
                report(row)
            next_eval += every_s
        if trained >= budget_s:
            return curve
        t0 = time.perf_counter()
        advance(learner)
        trained += time.perf_counter() - t0


def samuel(learned_on: Scenario, budget_s: float, every_s: float, episodes: int, seed: int, calib_s: float = 0.0,
           report: Callable[[dict], None] | None = None, threads: int = 1,
           world: str = "model") -> tuple[Learner, dict]:  # fmt: skip
    """SAMUEL with the defaults of ``anytime learn`` on ``learned_on``'s model (or, with ``world="physics"``,
    practising in the physics world itself), until ``budget_s`` seconds (the ``calib_s`` spent making that model
    included)."""
    learner = new_learner(learned_on, seed)
    learner.threads = threads
    if world == "physics":
        learner.practise_in(make_world(learned_on, "physics"))
    curve = samuel_phase(learner, learned_on, budget_s, every_s, episodes, seed, calib_s, report)
    return learner, {"curve": curve, **summary(curve)}


def samuel_recovery(learner: Learner, scenario: Scenario, target: TargetSpeed, budget_s: float, every_s: float,
                    episodes: int, seed: int, report: Callable[[dict], None] | None = None) -> dict:  # fmt: skip
    """The anytime loop's restart on a changed target (the speed monitor's fit given, not estimated)."""
    after = at(scenario, target.mean, target.sd)
    learner.restart(target)
    curve = samuel_phase(learner, after, budget_s, every_s, episodes, seed, 0.0, report)
    return {"curve": curve, **summary(curve), **recovered(curve)}


def summary(curve: list[dict]) -> dict:
    return {"final": curve[-1] if curve else None, "time_to": {str(x): first(curve, x) for x in LEVELS},
            "steps_to": {str(x): first(curve, x, "timesteps") for x in LEVELS}}  # fmt: skip


def first(curve: list[dict], level: float, key: str = "train_s") -> float | None:
    """Learning seconds (or steps) to the first physics score at or above ``level``."""
    return next((c[key] for c in curve if c["physics"] >= level), None)


def recovered(curve: list[dict]) -> dict:
    """The score right after the change, and the time to within ``RECOVERED_WITHIN`` of the phase's final."""
    if not curve:
        return {"at_change": None, "recovered_s": None}
    final = curve[-1]["physics"]
    return {"at_change": curve[0]["physics"], "recovered_s": first(curve, final - RECOVERED_WITHIN)}


def race(scenario: Scenario, config: Any, seed: int, recover_s: float, move_to: TargetSpeed,
         progress: Callable[[str], None] | None = None, model: str = "calibrate") -> dict:  # fmt: skip
    """The model both learn on (timed), then PPO and SAMUEL, each until ``config.budget_s`` seconds
    with that time included; then each recovers from ``move_to``. The result holds the config as it ran
    (``world`` follows ``model``)."""
    from . import ppo

    t0 = time.perf_counter()
    say = progress or (lambda _: None)

    def reporter(who: str) -> Callable[[dict], None]:
        return lambda r: say(f"{who:>16}: {r['train_s']:6.1f} s {r['timesteps']:>11,} steps  model {r['model']:.3f}  "
                             f"physics {r['physics']:.3f}")  # fmt: skip

    config = dataclasses.replace(config, world="physics" if model == "physics" else "model")  # the one place it is set
    if model == "physics":  # the ceiling: both practise in the world they are scored in
        learned_on, info = scenario, {"model": "physics"}
    else:
        learned_on, info, _ = with_model(scenario, model, seed=seed)  # both learn on the first fit: no refits
    calib_s = time.perf_counter() - t0
    say("model: none, both practise in the physics world itself (the ceiling)" if model == "physics"
        else f"model: {model} ({calib_s:.1f} s, counted in each learner's budget)")  # fmt: skip
    out: dict = {"config": dataclasses.asdict(config), "seed": seed, "budget_s": config.budget_s,
                 "levels": list(LEVELS), "model": model, "calibration_s": calib_s, "learned_on": info}  # fmt: skip
    net = ppo.make(learned_on, config, seed)
    curve = ppo.phase(net, learned_on, config, config.budget_s, seed, reporter("PPO"), start_s=calib_s)
    out["ppo"] = {"curve": curve, **summary(curve)}
    learner, out["samuel"] = samuel(learned_on, config.budget_s, config.eval_every_s, config.eval_episodes, seed,
                                    calib_s, reporter("SAMUEL"), config.torch_threads, config.world)  # fmt: skip
    if recover_s > 0:
        after = at(learned_on, move_to.mean, move_to.sd)
        ppo.retarget(net, after, config, seed)
        curve = ppo.phase(net, after, config, recover_s, seed, reporter("PPO fine-tune"))
        rec = {"ppo": {"curve": curve, **summary(curve), **recovered(curve)}}
        rec["samuel"] = samuel_recovery(learner, learned_on, move_to, recover_s, config.eval_every_s,
                                        config.eval_episodes, seed, reporter("SAMUEL restart"))  # fmt: skip
        out["recovery"] = {"target": [move_to.mean, move_to.sd], "budget_s": recover_s, **rec}
    out["wall_s"] = time.perf_counter() - t0
    return out
