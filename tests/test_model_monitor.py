"""The model monitor inside the anytime loop, at --quick size: calibration, refits when the world
changes, disagreement when no catalogue model agrees, and the performance trigger."""

import dataclasses

import numpy as np
import pytest

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.loop.anytime import run
from anytime_learning.experiments.runtime.evaluate import evaluate
from anytime_learning.experiments.studies.lesion import quick
from anytime_learning.monitor.fitting import CANDIDATES
from anytime_learning.monitor.model_monitor import ModelMonitor
from anytime_learning.world import effects as E
from tests.conftest import on_ideal

# On the ideal vehicle the catalogue closes the gap exactly, so these checks are of the monitor's mechanics: the
# fitted values are the physical settings. (On the boat no catalogue model agrees; that case is a test of its own.)


def short(scenario, schedule, **anytime):
    ac = dataclasses.replace(scenario.anytime, episodes=schedule[-1].last, schedule=tuple(schedule), block_eval_episodes=100,
                             record=False, **anytime)  # fmt: skip
    return dataclasses.replace(scenario, anytime=ac)


def seg(first, last, **fx):
    from anytime_learning.experiments.config.anytime import Segment

    return Segment(first, last, 250.0, 33.3, E.Effects(**fx) if fx else None)


def test_after_the_first_calibration_the_model_predicts_the_physics_payoff() -> None:
    sc = short(on_ideal(load("table1")), [seg(1, 30)])
    r = run(sc, "anytime_model", 0)
    (cal,) = [f for f in r["model_fits"] if f["reason"] == "calibration"]
    assert cal["episode"] == sc.monitor.model.calibrate_after and cal["explained"] and cal["restart"]
    assert set(cal["effects"]) == {"speed_lag", "turn_rate_limit"}
    # from what a deployment records (the default): the tracker's own lag and limit to 2%, the target's (from its
    # measured track, 12 episodes) inside the intervals the fit gives
    assert cal["params"]["speed_lag"][0] == pytest.approx(1.0, rel=0.02)
    assert cal["params"]["turn_rate_limit"][0] == pytest.approx(45.0, rel=0.02)
    for nm, truth in (("speed_lag", 0.5), ("turn_rate_limit", 60.0)):
        lo, hi = cal["intervals"][nm][1]
        assert lo <= truth <= hi and np.isfinite(hi - lo), (nm, lo, hi)
    # the strategy in use, scored by the calibrated model and by the physics world on the same 1000 episodes
    from anytime_learning.agents.rules import from_dict
    from anytime_learning.monitor.fitting import model_with

    model = model_with(sc.world.model, {k: np.array(v) for k, v in cal["params"].items()})
    cal_sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, model=model))
    st = from_dict(r["strategies"][str(r["block_strategy"][-1])])
    m = evaluate([st], cal_sc, "model", 1000, 5).mean
    p = evaluate([st], cal_sc, "physics", 1000, 5).mean
    plain = evaluate([st], sc, "model", 1000, 5).mean
    assert abs(m - p) <= 0.03, (m, p)
    assert abs(plain - p) > abs(m - p)  # and the plain model did not


def test_an_effect_that_comes_is_fitted_at_its_size_and_one_that_goes_is_dropped() -> None:
    sc = short(on_ideal(load("table1")), [seg(1, 30), seg(31, 80, sensor_bias=E.SensorBias(-300.0)), seg(81, 120)])
    r = run(sc, "anytime_model", 1)
    fits = [f for f in r["model_fits"] if f["restart"]]
    came = [f for f in fits if "sensor_bias" in f["effects"] and 31 <= f["episode"] <= 80]
    assert came and came[0]["episode"] <= 31 + 30, [(f["episode"], f["effects"]) for f in fits]
    lo, hi = came[-1]["intervals"]["sensor_bias"][0]
    assert lo <= -300.0 <= hi and came[-1]["explained"]
    went = [f for f in fits if f["episode"] > 80 and "sensor_bias" not in f["effects"]]
    assert went and went[0]["episode"] <= 81 + 30
    assert not r["disagreements"]


def test_an_effect_left_out_of_the_candidates_is_a_disagreement_and_the_performance_trigger_fires() -> None:
    sc = short(on_ideal(load("table1")), [seg(1, 30), seg(31, 110, actuation_delay=E.ActuationDelay(3))])
    mm = dataclasses.replace(sc.monitor.model, candidates=tuple(c for c in CANDIDATES if c != "actuation_delay"))
    # privileged: the trigger's mechanics. From a deployment's record (seed 2) the monitor's best catalogue model at
    # episode 55 (a slow lag and a turn acceleration) closes 0.64 of the gap, so it restarts on that model, and the
    # executed payoffs then match its predictions: the performance test has nothing to catch
    privileged = dataclasses.replace(sc.diagnosis, privileged=True)
    sc = dataclasses.replace(sc, monitor=dataclasses.replace(sc.monitor, model=mm), diagnosis=privileged)
    r = run(sc, "anytime_model", 2)
    assert r["disagreements"] and 31 <= r["disagreements"][0]["episode"] <= 31 + 50, r["disagreements"]
    assert any(p["episode"] > 31 for p in r["performance_checks"]), r["performance_checks"]
    assert any(x["reason"] == "performance" for x in r["restarts"])
    assert len(r["blocks"]) == 11 and all(np.isfinite(r["blocks"]))


def test_an_effect_left_out_that_the_residual_can_express_restarts_learning_with_the_residual() -> None:
    """A sensor's bias the catalogue may not name: the residual's reading constant takes it, at its size, and
    the learner restarts on the catalogue's model plus the residual (judged by what the two close together)."""
    sc = short(on_ideal(load("table1")), [seg(1, 30), seg(31, 90, sensor_bias=E.SensorBias(-260.0))])
    mm = dataclasses.replace(sc.monitor.model, candidates=tuple(c for c in CANDIDATES if c != "sensor_bias"))
    sc = dataclasses.replace(sc, monitor=dataclasses.replace(sc.monitor, model=mm))
    r = run(sc, "anytime_model", 3)
    took = [f for f in r["model_fits"] if f["restart"] and f["kind"] == "catalogue and residual" and f["episode"] > 31]
    assert took, [(f["episode"], f["kind"], f["restart"], f.get("closure")) for f in r["model_fits"]]
    const = took[0]["residual"]["tracker.range_reading"]["const"]
    assert abs(const + 260.0) < 0.1 * 260.0, const
    assert took[0]["closure"] >= sc.diagnosis.min_closure and "sensor_bias" not in took[0]["effects"]


def test_the_model_monitor_is_a_river_style_estimator() -> None:
    sc = on_ideal(load("table1"))
    m = ModelMonitor(sc.monitor.model, sc.diagnosis, sc.world.task, sc.world.model)
    assert m.config is sc.monitor.model and m.initial_model is sc.world.model  # arguments kept as given
    assert m.checks == 0 and m.n == 0 and m.agrees is None and m.changed is None and m.fits == []
    with pytest.raises(AttributeError):
        m.model = None  # type: ignore[misc]
    m._window.append((1, None))  # the state is rebuilt by _reset, not by hand
    m._reset()
    assert m.n == 0


def test_quick_study_with_three_conditions_reports_every_pair(tmp_path) -> None:
    from anytime_learning.experiments.studies.lesion import run_study

    sc = quick(load("effects"))
    sc = dataclasses.replace(sc, anytime=dataclasses.replace(sc.anytime, record=False, block_eval_episodes=50, seeds=2))
    res = run_study(sc, tmp_path, progress=False)
    b = res["blocks"][-1]
    assert res["conditions"] == ["anytime", "anytime_model", "baseline"]
    assert set(b) >= {"anytime", "anytime_model", "baseline", "p_values", "p_value", "effects"}
    assert set(b["p_values"]) == {"anytime_model vs anytime", "anytime_model vs baseline", "anytime vs baseline"}
    assert set(res["model_fits"]) == {f"{c}-seed{s}" for c in res["conditions"] for s in (0, 1)}
    assert all(not v for k, v in res["model_fits"].items() if not k.startswith("anytime_model"))
    assert any(res["model_fits"][f"anytime_model-seed{s}"] for s in (0, 1))
    header = (tmp_path / "blocks.csv").read_text().splitlines()[0]
    assert "anytime_model_mean" in header and "p anytime_model vs anytime" in header
    assert (tmp_path / "figure4.png").stat().st_size > 0
