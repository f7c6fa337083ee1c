"""Suspend and resume: the learner's whole state in one ``.npz`` (no pickle).

Population, strengths, ages and activities, the case memory, the hypothesis, the history and
the generator's state all go in; a resumed learner continues exactly as if it had never stopped.
"""

from __future__ import annotations

import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..agents.rules import Strategy
from ..world.model import ModelParams
from ..world.task import TargetSpeed, TaskParams
from .config import LearnerConfig
from .samuel import Case, Hypothesis, Learner

_FIELDS = ("lo", "hi", "turn", "speed", "mean", "var", "default", "age", "activity")
FORMAT = 1


def _pack(prefix: str, strategies: list[Strategy], out: dict[str, np.ndarray]) -> None:
    out[f"{prefix}counts"] = np.array([len(s) for s in strategies], np.int64)
    for f in _FIELDS:
        parts = [getattr(s, f) for s in strategies]
        out[f"{prefix}{f}"] = np.concatenate(parts) if parts else np.zeros(0)
    out[f"{prefix}names"] = np.array([s.name for s in strategies], dtype=str)


def _unpack(prefix: str, z: dict[str, np.ndarray]) -> list[Strategy]:
    counts = z[f"{prefix}counts"]
    bounds = np.concatenate([[0], np.cumsum(counts)])
    out = []
    for k in range(len(counts)):
        sl = slice(bounds[k], bounds[k + 1])
        kw = {f: z[f"{prefix}{f}"][sl] for f in _FIELDS}
        out.append(Strategy(name=str(z[f"{prefix}names"][k]), **kw))
    return out


def dumps(learner: Learner) -> bytes:
    """The state as the bytes of an ``.npz`` file (write them atomically)."""
    arrays: dict[str, np.ndarray] = {}
    _pack("pop_", learner.population, arrays)
    _pack("case_", [c.strategy for c in learner.cases], arrays)
    arrays["case_keys"] = np.array([c.key for c in learner.cases]).reshape(len(learner.cases), 3)
    arrays["case_scores"] = np.array([c.score for c in learner.cases])
    h = learner.hypothesis
    _pack("hyp_", [h.strategy] if h else [], arrays)
    if learner.fitness is not None:
        arrays["fitness"] = learner.fitness
    meta = {
        "format": FORMAT,
        "generation": learner.generation,
        "epoch": learner.epoch,
        "target": [learner.target.mean, learner.target.sd],
        "target_max_turn_deg": learner.task.target_max_turn_deg,
        "rng": learner.rng.bit_generator.state,
        "hypothesis": {"score": h.score, "generation": h.generation} if h else None,
        "history": learner.history,
        "baseline": learner.baseline,
    }
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def load(path: Path, config: LearnerConfig, task: TaskParams, model: ModelParams) -> Learner:
    """A learner from a saved state; the configuration comes from the scenario, as before."""
    with np.load(Path(path), allow_pickle=False) as f:
        z = {k: f[k] for k in f.files}
    meta = json.loads(str(z["meta"]))
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: learner state format {meta.get('format')}; this version reads {FORMAT}")
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = meta["rng"]
    hyp = _unpack("hyp_", z)
    task = replace(task, target_max_turn_deg=meta["target_max_turn_deg"])
    learner = Learner(
        config=config,
        task=task,
        target=TargetSpeed(*meta["target"]),
        model=model,
        rng=rng,
        population=_unpack("pop_", z),
        generation=meta["generation"],
        epoch=meta["epoch"],
        cases=[
            Case(k, s, float(sc)) for k, s, sc in zip(z["case_keys"], _unpack("case_", z), z["case_scores"], strict=True)
        ],  # fmt: skip
        hypothesis=Hypothesis(hyp[0], meta["hypothesis"]["score"], meta["hypothesis"]["generation"]) if hyp else None,
        history=meta["history"],
        fitness=z.get("fitness"),
        baseline=meta.get("baseline"),
    )
    return learner
