"""The gap diagnosis, checked blind: the physics world has effects the diagnosis is not told about."""

import dataclasses

import numpy as np
import pytest
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies.diagnose import run_diagnosis
from anytime_learning.monitor.diagnosis import CANDIDATES, with_effects
from anytime_learning.world import effects as E
from anytime_learning.world.model import ModelParams

EPISODES = 300
MATRIX = {
    "current": [E.Current((50.0, 0.0)), E.Current((-40.0, 60.0))],
    "drag": [E.Drag(0.2), E.Drag(0.3)],
    "actuation_delay": [E.ActuationDelay(1), E.ActuationDelay(2)],
    "lateral_slip": [E.LateralSlip(0.4), E.LateralSlip(0.7)],
    "sensor_bias": [E.SensorBias(150.0), E.SensorBias(-300.0)],
}
DISTURBS = {"lateral_slip": "cross_track", "sensor_bias": "range_reading"}


def physics_with(**effects):
    sc = load("normal")
    phys = dataclasses.replace(sc.world.physics, effects=E.Effects(**effects))
    return dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=phys))


@pytest.fixture(scope="module")
def calibrated() -> tuple[ModelParams, dict]:
    """The built-in gap: diagnose the plain model on a physics world with no catalogue effect."""
    r, _, _ = run_diagnosis(physics_with(), ModelParams(), EPISODES, seed=100, bootstrap=50)
    model = with_effects(ModelParams(), {k: np.array(v) for k, v in r["verdict"]["params"].items()})
    return model, r


def test_built_in_limits_are_named_with_values_near_the_settings(calibrated) -> None:
    _, r = calibrated
    v = r["verdict"]
    assert {"speed_lag", "turn_rate_limit"} <= set(v["effects"])
    assert [c["name"] for c in r["candidates"][:2]] == ["turn_rate_limit", "speed_lag"]
    phys = load("normal").world.physics
    (lag_t, lag_m), (turn_t, turn_m) = v["params"]["speed_lag"], v["params"]["turn_rate_limit"]
    # within 25% of the settings; Chipmunk's one sub-step of integration lag (1/8 step) explains most of the rest
    assert lag_t == pytest.approx(phys.tracker.speed_time_constant, rel=0.25)
    assert lag_m == pytest.approx(phys.target.speed_time_constant, rel=0.3)
    assert turn_t == pytest.approx(phys.tracker.max_turn_rate_deg, rel=0.15)
    assert turn_m == pytest.approx(phys.target.max_turn_rate_deg, rel=0.15)
    assert v["closure"] > 0.9 and v["kstep_after"] < v["kstep_before"] / 3
    assert all("ci" in w for w in r["where"][:3]) and r["where"][0]["share"] >= r["where"][1]["share"]


def test_no_significant_gap_remains_against_a_model_that_has_them(calibrated) -> None:
    model, _ = calibrated
    found = [run_diagnosis(physics_with(), model, EPISODES, seed=s, bootstrap=0)[0]["verdict"]["explained"]
             for s in range(10)]  # fmt: skip
    assert sum(found) <= 1, found


def test_blind_matrix_each_effect_alone_at_two_magnitudes(calibrated) -> None:
    model, _ = calibrated
    first, closures = [], []
    for name, settings in MATRIX.items():
        for fx in settings:
            r, _, _ = run_diagnosis(physics_with(**{name: fx}), model, EPISODES, seed=1, bootstrap=0)
            first.append(r["candidates"][0]["name"] == name)
            closures.append(r["candidates"][0]["closure"] if first[-1] else 0.0)
            if first[-1]:
                assert r["verdict"]["effects"][:1] == [name]
    assert np.mean(first) >= 0.9, first
    assert min(c for c, f in zip(closures, first, strict=True) if f) >= 0.5, closures


def test_two_effects_at_once_are_both_found(calibrated) -> None:
    model, _ = calibrated
    r, _, _ = run_diagnosis(physics_with(current=E.Current((-40.0, 60.0)), sensor_bias=E.SensorBias(200.0)), model,
                            EPISODES, seed=2, bootstrap=0)  # fmt: skip
    assert set(r["verdict"]["effects"]) >= {"current", "sensor_bias"}
    assert r["verdict"]["closure"] > 0.7


@pytest.mark.parametrize("hidden", ["lateral_slip", "sensor_bias"])
def test_an_effect_left_out_of_the_candidates_is_unexplained_and_located(calibrated, hidden) -> None:
    model, _ = calibrated
    others = tuple(c for c in CANDIDATES if c != hidden)
    r, _, _ = run_diagnosis(physics_with(**{hidden: MATRIX[hidden][1]}), model, EPISODES, seed=3, candidates=others,
                            bootstrap=20)  # fmt: skip
    assert r["verdict"]["explained"] is False and r["verdict"]["significant_gap"] is True
    assert r["where"][0]["variable"].endswith(DISTURBS[hidden]), r["where"][0]


def test_diagnose_command_writes_its_outputs(tmp_path, capsys) -> None:
    import json

    from anytime_learning.experiments.cli.commands import main

    out = tmp_path / "d"
    assert main(["diagnose", "normal", "--episodes", "120", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res["verdict"]) >= {"effects", "explained", "closure", "task_gap_before", "task_gap_after"}
    for f in ("diagnosis.json", "report.md", "model.yaml", "residuals_by_situation.png", "candidate_ranking.png",
              "overlay_before_after.png", "diagnosis.rrd"):  # fmt: skip
        assert (out / f).stat().st_size > 0, f
    d = json.loads((out / "diagnosis.json").read_text())
    assert {"variable", "situation", "share"} <= set(d["where"][0])
    assert {"name", "params", "heldout_gap", "closure", "criterion"} <= set(d["candidates"][0])
    assert main(["diagnose", "normal", "--candidates", "drag,wind"]) == 2
