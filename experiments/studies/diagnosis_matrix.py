"""The diagnosis's experiment matrices, from the plain model with the settings a user gets
(``anytime diagnose SCENARIO``): every catalogue effect alone at three magnitudes, no-effect controls,
every effect withheld from the candidates, and pairs. ``anytime study-diagnosis`` runs them and the
slow tests assert on the same rows.

The magnitudes appear in no table of DESIGN.md and in no fast test. Each matrix runs on what a deployment records
(the pose tracker given) or, privileged, on the simulator's whole log.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ...monitor.config import ObservationConfig
from ...monitor.fitting import CANDIDATES
from ...monitor.verdict import Verdict
from ...world import effects as E
from ...world.params import ModelParams
from ..config.scenario import load
from ..runtime.files import tie_to_parent
from .diagnose import run_diagnosis

BUILT_IN = {"speed_lag", "turn_rate_limit"}
MAGNITUDES = {
    "current": [(25.0, -15.0), (-35.0, 20.0), (0.0, 60.0)],
    "drag": [0.08, 0.15, 0.25],
    "actuation_delay": [4, 5, 6],
    "lateral_slip": [0.25, 0.55, 0.85],
    "sensor_bias": [80.0, -180.0, 400.0],
}
PAIRS = [
    {"current": (-20.0, 25.0), "sensor_bias": 90.0},
    {"drag": 0.12, "actuation_delay": 2},
    {"lateral_slip": 0.45, "current": (30.0, -10.0)},
    {"drag": 0.2, "lateral_slip": 0.35},
]
MATRICES = ("blind", "controls", "withheld", "pairs")


Job = tuple[dict, int, bool, ObservationConfig | None]


def jobs(kind: str, observation: ObservationConfig | None = None) -> list[Job]:
    """(effects on, seed, withhold the effects from the candidates, the pose tracker; None: privileged) of one
    matrix."""
    o = observation
    if kind == "blind":
        return [({name: m}, seed, False, o) for name, mags in MAGNITUDES.items() for m in mags for seed in (11, 12, 13)]
    if kind == "controls":
        return [({}, seed, False, o) for seed in range(100, 120)]
    if kind == "withheld":
        return [({name: m}, seed, True, o) for name, mags in MAGNITUDES.items() for m in mags for seed in (21, 22)]
    if kind == "pairs":
        return [(p, seed, False, o) for p in PAIRS for seed in (31, 32)]
    raise ValueError(f"matrix {kind!r}; allowed: {', '.join(MATRICES)}")


def _effect(name: str, value: object) -> object:
    return E.CATALOGUE[name](tuple(value) if name == "current" else value)


def one(job: Job) -> dict:
    """One diagnosis of the normal scenario's physics world with ``spec``'s effects on, on the ideal vehicle: there
    each effect lies in the catalogue's family, so the matrix measures the diagnosis's naming and closure. (On the
    boat the physics itself is out of the family; ``anytime diagnose normal`` says what remains there.)"""
    spec, seed, withhold, observation = job
    fx = {k: _effect(k, v) for k, v in spec.items()}
    sc = load("normal")
    phys = dataclasses.replace(sc.world.physics, vehicle="ideal", effects=E.Effects(**fx))
    sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=phys),
                             diagnosis=dataclasses.replace(sc.diagnosis, privileged=observation is None),
                             monitor=dataclasses.replace(sc.monitor, observation=observation or ObservationConfig()))  # fmt: skip
    cands = tuple(c for c in CANDIDATES if c not in fx) if withhold else None
    r, _, _ = run_diagnosis(sc, ModelParams(), seed=seed, candidates=cands, bootstrap=0)
    v = r["verdict"]
    return {"spec": {k: list(x) if isinstance(x, tuple) else x for k, x in spec.items()}, "seed": seed, "withheld": withhold,
            "named": sorted(set(v.effects) - BUILT_IN), "explained": v.explained, "closure": v.closure,
            "params": v.params, "intervals": v.intervals, "discovered": v.discovered,
            "remaining_gap": dataclasses.asdict(v.remaining_gap), "residual": v.residual, "residual_closure": v.residual_closure,
            "task_gap": [v.task_gap_before, v.task_gap_after, v.task_gap_residual], "wall_s": r["wall_s"],
            "mode": r["mode"], "covered": covered(spec, v)}  # fmt: skip


def covered(spec: dict, v: Verdict) -> dict[str, bool]:
    """Per effect of ``spec`` that the verdict names, whether its 95% interval holds the true setting."""
    out = {}
    for name, value in spec.items():
        iv = v.intervals.get(name)
        if name in v.params and iv is not None:
            truth = np.atleast_1d(np.array(value, float))
            lo, hi = np.array(iv, float).T
            out[name] = bool(((lo - 1e-9 <= truth) & (truth <= hi + 1e-9)).all())
    return out


def run(kind: str, workers: int = 2, observation: ObservationConfig | None = None) -> list[dict]:
    with ProcessPoolExecutor(max(1, workers), initializer=tie_to_parent, initargs=(os.getpid(),)) as pool:
        return list(pool.map(one, jobs(kind, observation)))


def summary(kind: str, rows: list[dict]) -> dict:
    """The figures each matrix is judged by."""
    right = [set(r["named"]) == set(r["spec"]) for r in rows]
    out: dict = {"cases": len(rows), "named_exactly": int(sum(right)), "explained": int(sum(r["explained"] for r in rows)),
                 "min_closure": float(min(r["closure"] for r in rows)), "max_wall_s": float(max(r["wall_s"] for r in rows)),
                 "median_wall_s": float(np.median([r["wall_s"] for r in rows]))}  # fmt: skip
    if kind == "controls":
        out["nothing_named"] = int(sum(not r["named"] for r in rows))
    if kind == "withheld":
        out["discovered_closure"] = {name: [round(sum(d["heldout_closure"] for d in r["discovered"]), 3)
                                            for r in rows if name in r["spec"]] for name in MAGNITUDES}  # fmt: skip
    cov = [c for r in rows for c in r.get("covered", {}).values()]
    out["interval_coverage"] = [int(sum(cov)), len(cov)]  # named effects whose interval holds the truth
    if kind in ("blind", "pairs"):
        out["misnamed"] = [(r["spec"], r["named"]) for r, ok in zip(rows, right, strict=True) if not ok]
    return out
