"""``anytime learn``: SAMUEL on the model for N generations, with its outputs."""

from __future__ import annotations

import csv
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.rules import dump
from experiments import evaluate as ev
from experiments.io import write_bytes_atomic, write_json_atomic, write_text_atomic
from experiments.scenario import Scenario
from experiments.scenario import dump as dump_scenario
from experiments.seeding import generator
from learning import state
from learning.samuel import Learner

CURVE_KEYS = ("generation", "epoch", "best", "mean", "hypothesis", "rules")


@dataclass
class LearnResult:
    learner: Learner
    model_score: float
    physics_score: float
    wall_s: float


def new_learner(scenario: Scenario, seed: int) -> Learner:
    w = scenario.world
    return Learner(scenario.learning, w.task, w.target, w.model, generator(seed, "learner"))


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
) -> LearnResult:
    """Run (or continue: from ``OUT/state.npz`` with ``resume``, or a given ``learner``) to ``generations``
    generations; score the final hypothesis in both worlds."""
    t0 = time.perf_counter()
    sfile = out / "state.npz" if out else None
    if learner is None and resume and sfile is not None and sfile.exists():
        w = scenario.world
        learner = state.load(sfile, scenario.learning, w.task, w.model)
    if learner is None:
        learner = new_learner(scenario, seed)
    if out:
        write_text_atomic(out / "config.yaml", dump_scenario(scenario))
    while learner.generation < generations:
        rec = learner.step()
        g = learner.generation
        if progress and (g % 10 == 0 or g == generations):
            h = rec["hypothesis"]
            hs = f"{h:.3f}" if h is not None else "-"
            print(f"generation {g:>5}/{generations}  best {rec['best']:.3f}  mean {rec['mean']:.3f}  "
                  f"hypothesis {hs}  rules {rec['rules']:.1f}", file=sys.stderr, flush=True)  # fmt: skip
        if sfile is not None and checkpoint_every and g % checkpoint_every == 0:
            write_bytes_atomic(sfile, state.dumps(learner))
    hyp = learner.extract_hypothesis()
    best = hyp.strategy
    best.name = best.name or "learned"
    model = ev.evaluate([best], scenario, "model", score_episodes, seed).mean
    physics = ev.evaluate([best], scenario, "physics", score_episodes, seed).mean
    wall = time.perf_counter() - t0
    if out:
        write_bytes_atomic(sfile, state.dumps(learner))
        write_text_atomic(out / "best.yaml", dump(best))
        write_text_atomic(out / "curve.csv", curve_csv(learner.history))
        write_json_atomic(
            out / "learn.json",
            {
                "generations": learner.generation,
                "seed": seed,
                "model_score": model,
                "physics_score": physics,
                "gap": model - physics,
                "wall_s": wall,
                "curve": learner.history,
            },  # fmt: skip
        )
        record_curves(out / "learn.rrd", learner.history)
    return LearnResult(learner, model, physics, wall)


def curve_csv(history: list[dict]) -> str:
    ops = sorted({k for r in history for k in r.get("operators", {})})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow([*CURVE_KEYS, *ops])
    for r in history:
        w.writerow([r[k] if r[k] is not None else "" for k in CURVE_KEYS] + [r["operators"].get(o, 0) for o in ops])
    return buf.getvalue()


def record_curves(path: Path, history: list[dict], prefix: str = "learning") -> None:
    import rerun.blueprint as rrb  # noqa: PLC0415

    from experiments.recording import Recording  # noqa: PLC0415

    bp = rrb.Blueprint(
        rrb.Vertical(
            rrb.TimeSeriesView(origin=f"{prefix}/score", name="fitness and hypothesis"),
            rrb.TimeSeriesView(origin=f"{prefix}/rules", name="rules per strategy"),
            rrb.TimeSeriesView(origin=f"{prefix}/operators", name="operator counts"),
        )
    )
    rec = Recording(path, "anytime-learn", bp)
    log_curves(rec.rec, history, prefix)
    rec.close()


def log_curves(rec, history: list[dict], prefix: str = "learning") -> None:  # noqa: ANN001
    import rerun as rr  # noqa: PLC0415

    if not history:
        return
    gen = np.array([r["generation"] for r in history])
    idx = [rr.TimeColumn("generation", sequence=gen)]
    for k in ("best", "mean"):
        rec.send_columns(f"{prefix}/score/{k}", indexes=idx, columns=rr.Scalars.columns(scalars=[r[k] for r in history]))
    hyp = np.array([np.nan if r["hypothesis"] is None else r["hypothesis"] for r in history])
    rec.send_columns(f"{prefix}/score/hypothesis", indexes=idx, columns=rr.Scalars.columns(scalars=hyp))
    rec.send_columns(f"{prefix}/rules", indexes=idx, columns=rr.Scalars.columns(scalars=[r["rules"] for r in history]))
    for o in sorted({k for r in history for k in r["operators"]}):
        vals = [r["operators"].get(o, 0) * 1.0 for r in history]
        rec.send_columns(f"{prefix}/operators/{o}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
