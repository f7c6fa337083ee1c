"""The diagnosis's experiment checks, from the plain model with the default settings a user gets
(``anytime diagnose SCENARIO``): every catalogue effect at three magnitudes, 20 no-effect seeds,
every effect withheld from the candidates, and pairs. About 15 minutes on 2 cores, so marked slow.

Magnitudes appear in no table of DESIGN.md and in no other test.
"""

import dataclasses
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies.diagnose import run_diagnosis
from anytime_learning.monitor.fitting import CANDIDATES
from anytime_learning.world import effects as E
from anytime_learning.world.model import ModelParams

pytestmark = pytest.mark.slow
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


def _effect(name: str, value: object) -> object:
    return E.CATALOGUE[name](tuple(value) if name == "current" else value)


def _one(job: tuple) -> dict:
    spec, seed, withhold = job
    fx = {k: _effect(k, v) for k, v in spec.items()}
    sc = load("normal")
    sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=dataclasses.replace(
        sc.world.physics, effects=E.Effects(**fx))))  # fmt: skip
    cands = tuple(c for c in CANDIDATES if c not in fx) if withhold else None
    r, _, _ = run_diagnosis(sc, ModelParams(), seed=seed, candidates=cands, bootstrap=0)
    v = r["verdict"]
    return {"spec": spec, "named": set(v["effects"]) - BUILT_IN, "explained": v["explained"], "closure": v["closure"],
            "params": v["params"], "discovered": v["discovered"], "wall_s": r["wall_s"]}  # fmt: skip


def run_all(jobs: list[tuple]) -> list[dict]:
    with ProcessPoolExecutor(2) as pool:
        return list(pool.map(_one, jobs))


def test_blind_matrix_each_effect_alone_at_three_magnitudes() -> None:
    jobs = [({name: m}, seed, False) for name, mags in MAGNITUDES.items() for m in mags for seed in (11, 12, 13)]
    res = run_all(jobs)
    right = [r["named"] == set(r["spec"]) for r in res]
    assert np.mean(right) >= 0.95, [(r["spec"], r["named"]) for r in res if r["named"] != set(r["spec"])]
    assert min(r["closure"] for r in res) >= 0.7
    assert max(r["wall_s"] for r in res) <= 60  # two at a time on two cores; one alone takes under 30 s


def test_no_effect_controls_name_nothing_beyond_the_built_in_limits() -> None:
    res = run_all([({}, seed, False) for seed in range(100, 120)])
    assert sum(not r["named"] for r in res) >= 19, [r["named"] for r in res]
    assert sum(r["explained"] for r in res) >= 19


def test_every_effect_withheld_is_unexplained_and_discovered() -> None:
    jobs = [({name: m}, seed, True) for name, mags in MAGNITUDES.items() for m in mags for seed in (21, 22)]
    res = run_all(jobs)
    assert np.mean([not r["explained"] for r in res]) >= 0.9, [(r["spec"], r["explained"]) for r in res]
    for name in ("current", "sensor_bias", "drag"):
        for r in (r for r in res if name in r["spec"]):
            assert sum(d["heldout_closure"] for d in r["discovered"]) >= 0.5, (r["spec"], r["discovered"])


def test_pairs_are_both_found_and_no_third() -> None:
    res = run_all([(p, seed, False) for p in PAIRS for seed in (31, 32)])
    assert all(r["named"] == set(r["spec"]) for r in res), [(r["spec"], r["named"]) for r in res]
