"""The gap diagnosis from the plain model, checked blind: the physics world has effects the
diagnosis is not told about. The full matrices (every effect at three magnitudes, 20 no-effect
seeds, every effect withheld, pairs) are in ``test_diagnosis_slow.py``."""

import dataclasses
import json

import numpy as np
import pytest
from scipy import stats

from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies.diagnose import run_diagnosis
from anytime_learning.monitor.diagnosis import holm, lr_p_value
from anytime_learning.monitor.fitting import CANDIDATES, SPACE, _intervals, _unidentifiable
from anytime_learning.world import effects as E
from anytime_learning.world.params import ModelParams

EPISODES = 300
BUILT_IN = {"speed_lag", "turn_rate_limit"}


def physics_with(**effects):
    """The ideal vehicle with ``effects``: a world the catalogue can close exactly, so each check is of the diagnosis
    itself (the boat's out-of-family gap is measured in ``anytime diagnose normal``). Privileged: these checks hold
    the precision the simulator's whole log allows (a deployment's record: ``test_observable.py``)."""
    sc = load("normal")
    phys = dataclasses.replace(sc.world.physics, vehicle="ideal", effects=E.Effects(**effects))
    sc = dataclasses.replace(sc, diagnosis=dataclasses.replace(sc.diagnosis, privileged=True))
    return dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=phys))


def diagnose(effects: dict, seed: int, candidates: tuple = CANDIDATES) -> dict:
    r, _, _ = run_diagnosis(physics_with(**effects), ModelParams(), EPISODES, seed=seed, candidates=candidates, bootstrap=0)
    return r


@pytest.fixture(scope="module")
def plain() -> dict:
    r, _, _ = run_diagnosis(physics_with(), ModelParams(), EPISODES, seed=100, bootstrap=50)
    return r


def test_from_the_plain_model_the_built_in_limits_come_out_at_their_settings(plain) -> None:
    v = plain["verdict"]
    assert set(v.effects) == BUILT_IN and v.explained and not v.remaining_gap.significant
    phys = load("normal").world.physics.ideal
    (lag_t, lag_m), (turn_t, turn_m) = v.params["speed_lag"], v.params["turn_rate_limit"]
    # the model moves in the engine's order, so the fitted values are the physical settings themselves
    assert lag_t == pytest.approx(phys.tracker.speed_time_constant, rel=0.01)
    assert lag_m == pytest.approx(phys.target.speed_time_constant, rel=0.01)
    assert turn_t == pytest.approx(phys.tracker.max_turn_rate_deg, rel=0.01)
    assert turn_m == pytest.approx(phys.target.max_turn_rate_deg, rel=0.01)
    for nm, val in v.params.items():  # and the settings lie inside the reported intervals
        lo, hi = np.array(v.intervals[nm]).T
        assert (lo <= np.array(val) + 1e-9).all() and (np.array(val) <= hi + 1e-9).all()
    assert v.closure > 0.99 and v.kstep_after < v.kstep_before / 100
    assert v.remaining_gap.one_step_rms < 1.0 and v.discovered == [] and v.inseparable == []
    assert all("ci" in w for w in plain["where"][:3]) and plain["where"][0]["share"] >= plain["where"][1]["share"]


@pytest.mark.parametrize("name,fx", [("current", E.Current((-15.0, 35.0))), ("drag", E.Drag(0.11)),
                                     ("actuation_delay", E.ActuationDelay(3)), ("lateral_slip", E.LateralSlip(0.65)),
                                     ("sensor_bias", E.SensorBias(-240.0))])  # fmt: skip
def test_one_hidden_effect_is_named_alone_and_explained(name, fx) -> None:
    v = diagnose({name: fx}, seed=5)["verdict"]
    assert set(v.effects) - BUILT_IN == {name}, v.effects
    assert v.explained and v.closure >= 0.7
    truth = np.array(fx.velocity if name == "current" else [getattr(fx, f.name) for f in dataclasses.fields(fx)], float)
    np.testing.assert_allclose(v.params[name], truth, rtol=0.05, atol=2.0 if name == "sensor_bias" else 0.01)


def test_a_current_left_out_comes_back_as_a_constant_world_frame_drift() -> None:
    cands = tuple(c for c in CANDIDATES if c != "current")
    v = diagnose({"current": E.Current((40.0, -25.0))}, seed=6, candidates=cands)["verdict"]
    assert not v.explained and v.remaining_gap.significant
    terms = {d["variable"]: d for d in v.discovered}
    for who in ("tracker", "target"):  # the constant term of the missing world-frame motion points the current's way
        cx = terms[f"{who}.dx"]["coefficients"].get("const", 0.0)
        cy = terms[f"{who}.dy"]["coefficients"].get("const", 0.0)
        assert cx > 10 and cy < -5 and abs(np.arctan2(cy, cx) - np.arctan2(-25.0, 40.0)) < 0.3, (who, cx, cy)
    assert sum(d["heldout_closure"] for d in v.discovered) >= 0.5
    assert all(d["support"] in ("strong", "weak") for d in v.discovered)
    assert all(len(d["coefficients"]) <= 3 for d in v.discovered)
    # put into the model as its residual (coefficients refitted through its step), the drift is the current itself
    for who in ("tracker", "target"):
        got = [v.residual[f"{who}.{ax}"]["const"] for ax in ("dx", "dy")]
        np.testing.assert_allclose(got, [40.0, -25.0], rtol=0.03)
    assert v.residual_closure >= 0.8 and v.task_gap_residual <= v.task_gap_after + 0.005


def test_a_sensor_bias_left_out_is_a_constant_on_the_reading() -> None:
    cands = tuple(c for c in CANDIDATES if c != "sensor_bias")
    v = diagnose({"sensor_bias": E.SensorBias(210.0)}, seed=7, candidates=cands)["verdict"]
    assert not v.explained
    top = v.discovered[0]
    assert top["variable"] == "tracker.range_reading" and top["heldout_closure"] >= 0.5 and top["support"] == "strong"
    assert top["coefficients"]["const"] == pytest.approx(-210.0, rel=0.05)  # the model misses minus the bias
    assert v.residual["tracker.range_reading"]["const"] == pytest.approx(210.0, rel=0.05)  # and adds the bias back
    assert v.residual_closure >= 0.8


def test_likelihood_ratio_of_a_parameter_on_its_bound_is_a_chi_square_mixture() -> None:
    assert lr_p_value(3.84, 1, 0) == pytest.approx(stats.chi2.sf(3.84, 1))
    assert lr_p_value(3.84, 1, 1) == pytest.approx(0.5 * stats.chi2.sf(3.84, 1))  # half chi2(0), half chi2(1)
    want = 0.25 * 0 + 0.5 * stats.chi2.sf(6.0, 1) + 0.25 * stats.chi2.sf(6.0, 2)
    assert lr_p_value(6.0, 2, 2) == pytest.approx(want)
    assert lr_p_value(0.0, 2, 1) == 1.0
    assert [SPACE["drag"][0].null, SPACE["turn_rate_limit"][0].null] == [0.0, 180.0]


def test_holm_adjusts_step_down() -> None:
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5]


def test_a_parameter_the_residuals_do_not_depend_on_is_flagged_unidentifiable() -> None:
    class R:  # a least-squares result whose second parameter never moves the residuals
        x = np.array([0.2, 0.5])
        fun = np.ones(50)
        jac = np.stack([np.linspace(1, 2, 50), np.zeros(50)], axis=1)

    ci = _intervals(R(), ["speed_lag"])
    assert np.isfinite(ci["speed_lag"][0]).all() and not np.isfinite(ci["speed_lag"][1]).all()
    assert _unidentifiable(ci) == ["speed_lag.target"]


def test_diagnose_command_writes_its_outputs_and_strict_json(tmp_path, capsys) -> None:
    out = tmp_path / "d"
    ideal = tmp_path / "ideal.yaml"
    ideal.write_text("extends: normal\nworld:\n  physics:\n    vehicle: ideal\n")
    assert main(["diagnose", str(ideal), "--episodes", "120", "--out", str(out), "--json"]) == 0
    text = capsys.readouterr().out
    res = json.loads(text, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
    v = res["verdict"]
    assert set(v) >= {"effects", "explained", "closure", "remaining_gap", "inseparable", "discovered", "task_gap_after"}
    assert set(v["remaining_gap"]) >= {"one_step_rms", "floor", "p_value"}
    for f in ("diagnosis.json", "report.md", "model.yaml", "residuals_by_situation.png", "candidate_ranking.png",
              "overlay_before_after.png", "diagnosis.rrd"):  # fmt: skip
        assert (out / f).stat().st_size > 0, f
    import rerun as rr

    rows: dict[str, int] = {}
    for chunk in rr.chunk.RrdReader(str(out / "diagnosis.rrd")).stream().collect().stream():
        if not chunk.is_static:
            rows[str(chunk.entity_path)] = rows.get(str(chunk.entity_path), 0) + chunk.num_rows
    for e in ("/overlay/physics/tracker", "/overlay/physics/target", "/overlay/model_after/tracker",
              "/error/motion/before", "/error/motion/after", "/error/range/after", "/verdict"):  # fmt: skip
        assert rows.get(e, 0) > 0, (e, rows)
    # a deployment's record (the default): no target commands, so no model target; and the steps whose tracker
    # state the model has estimated (after the burn-in, between two measured poses) of the 10 recorded episodes
    assert "/overlay/model_after/target" not in rows and res["verdict"] and 0.5 * 10 * 20 < rows["/error/motion/before"] < 10 * 20
    report = (out / "report.md").read_text()
    assert "What remains" in report and "floor" in report and "Forward selection" in report
    # the diagnosed model, passed back, agrees with the world
    assert main(["diagnose", str(ideal), "--episodes", "120", "--model", str(out / "model.yaml"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)["verdict"]
    assert again["effects"] == [] and not again["remaining_gap"]["significant"] and not again["significant_gap"]
    assert main(["diagnose", "normal", "--candidates", "drag,wind"]) == 2


def test_two_candidates_the_data_cannot_tell_apart_are_reported_with_what_would_separate_them() -> None:
    from anytime_learning.monitor.config import DiagnosisConfig
    from anytime_learning.monitor.diagnosis import _Candidate, _inseparable
    from anytime_learning.monitor.fitting import Fit
    from anytime_learning.monitor.replay import LEVELS, VARIABLES

    rng = np.random.default_rng(0)
    t_n, n = 20, 40
    res_a = rng.normal(0, 1.0, (len(VARIABLES), t_n, n))
    res_b = res_a.copy()
    res_b[1, 15:, :] += 0.1  # b differs from a only in tracker cross-track, late in the episodes
    sit = {f: np.zeros((t_n, 2, n), np.int64) for f in LEVELS}
    sit["time"][15:] = 2  # "late"
    eps = lambda r: (r[:8] ** 2).sum(axis=(0, 1))
    a = _Candidate("drag", Fit({"drag": np.array([0.2])}), res_a, float(eps(res_a).sum()), eps(res_a))
    b = _Candidate("speed_lag", Fit({"speed_lag": np.array([1.3, 0.6])}), res_b, float(eps(res_b).sum()), eps(res_b))
    cur = 3.0 * a.gap  # both close two thirds of the current gap
    strategy = np.arange(n) % 2
    (rec,) = _inseparable(a, [b], cur, 0.0, DiagnosisConfig(), _Log(strategy), sit, ["pursue", "random-0"], rng)
    assert rec["pair"] == ["drag", "speed_lag"] and rec["p_value"] >= 0.01
    lo, hi = rec["difference_ci"]
    assert lo <= b.gap - a.gap <= hi
    assert rec["separated_by"]["variable"] == "tracker.cross_track" and rec["separated_by"]["situation"] == "time=late"
    far = _Candidate("drag", Fit({"drag": np.array([0.2])}), res_a, a.gap * 2.5, eps(res_a) * 2.5)
    assert _inseparable(a, [far], cur, 0.0, DiagnosisConfig(), _Log(strategy), sit, ["x", "y"], rng) == []


class _Log:
    def __init__(self, strategy: np.ndarray) -> None:
        self.strategy = strategy


@pytest.mark.parametrize("delay", [1, 3])
def test_the_true_model_replays_a_current_with_a_delay_exactly(delay: int) -> None:
    """Until the first command lands, the tracker holds its speed through the water; the replay used to hold its
    ground speed, so a current with a delay biased the fit (a speed lag of 1.017 or 1.040 with an interval that
    excluded the true 1.0, and a current 0.5% short)."""
    from anytime_learning.agents.defaults import default_strategies
    from anytime_learning.experiments.studies.diagnose import log_physics
    from anytime_learning.monitor.estimate import residuals
    from anytime_learning.monitor.fitting import model_with

    sc = physics_with(current=E.Current((-35.0, 50.0)), actuation_delay=E.ActuationDelay(delay))
    log = log_physics(sc, default_strategies(), 24, seed=61)
    ideal = sc.world.physics.ideal
    truth = model_with(ModelParams(), {
        "speed_lag": np.array([ideal.tracker.speed_time_constant, ideal.target.speed_time_constant]),
        "turn_rate_limit": np.array([ideal.tracker.max_turn_rate_deg, ideal.target.max_turn_rate_deg]),
        "current": np.array([-35.0, 50.0]), "actuation_delay": np.array([delay]),
    })  # fmt: skip
    motion = residuals(log, truth)[:-1]  # the variables of motion (the range reading's residual is its sensor noise)
    assert np.nanmax(np.abs(motion)) < 1e-6, np.nanmax(np.abs(motion))


def test_a_model_with_a_drift_and_a_delay_replays_its_own_episodes_exactly() -> None:
    """The floor: the model against episodes it made itself. With a residual drift (a current the catalogue did not
    name) and a delay, the replay must hold the tracker's speed through the water as the model has it."""
    from anytime_learning.agents.defaults import default_strategies
    from anytime_learning.experiments.studies.diagnose import log_physics
    from anytime_learning.monitor.gap import floor_residuals
    from anytime_learning.world.residual_terms import AgentResidual, PositionTerms, Residual

    sc = physics_with(actuation_delay=E.ActuationDelay(2))
    log = log_physics(sc, default_strategies(), 12, seed=62)
    drift = AgentResidual(dx=PositionTerms(const=-28.0), dy=PositionTerms(const=33.0))
    model = dataclasses.replace(ModelParams(E.Extensions(actuation_delay=E.ActuationDelay(2), current=E.Current((10.0, 0.0)))),
                                residual=Residual(drift, drift))  # fmt: skip
    floor = floor_residuals(log, default_strategies(), sc.world.task, sc.world.target, model)[:-1]
    assert np.nanmax(np.abs(floor)) < 1e-6, np.nanmax(np.abs(floor))


def test_a_refit_searches_a_chosen_delay_again_among_its_neighbours() -> None:
    """A delay chosen one step short (an effect chosen before it stood in for the step) is put right at the next
    refit, with the chosen effects' values as they were fitted with it."""
    from anytime_learning.agents.defaults import default_strategies
    from anytime_learning.experiments.studies.diagnose import log_physics
    from anytime_learning.monitor.fitting import fit

    sc = physics_with(actuation_delay=E.ActuationDelay(5))
    log = log_physics(sc, default_strategies(), 40, seed=63)
    ideal = sc.world.physics.ideal
    fixed = {"speed_lag": np.array([0.8, 0.5]), "turn_rate_limit": np.array([50.0, 60.0]), "actuation_delay": np.array([4.0])}
    f = fit(log, ModelParams(), fixed, ["turn_rate_limit", "speed_lag", "actuation_delay"])
    assert f.values["actuation_delay"][0] == 5
    assert abs(f.values["speed_lag"][0] - ideal.tracker.speed_time_constant) < 0.01
    assert abs(f.values["turn_rate_limit"][0] - ideal.tracker.max_turn_rate_deg) < 0.5


def test_from_a_record_the_targets_parameters_are_held_and_unbounded() -> None:
    """A deployment's record replays the tracker alone: the catalogue fit cannot see the target's parameters, so it
    leaves them at the model's values (absent where the model has none) and does not bound them."""
    from anytime_learning.agents.defaults import default_strategies
    from anytime_learning.experiments.studies.diagnose import log_physics
    from anytime_learning.monitor.config import ObservationConfig
    from anytime_learning.monitor.fitting import fit
    from anytime_learning.monitor.observation import observe

    log = log_physics(physics_with(), default_strategies(), 40, seed=64)
    obs = observe(log, ObservationConfig(), np.random.default_rng(0))
    f = fit(obs, ModelParams(), {"speed_lag": np.array([1.0, 0.7])}, ["speed_lag", "acceleration_limit"])
    assert f.values["speed_lag"][1] == 0.7  # the model's own, untouched
    assert f.values["acceleration_limit"][3:].tolist() == [p.null for p in SPACE["acceleration_limit"][3:]]
    for key in ("speed_lag.target", "acceleration_limit.target", "acceleration_limit.target_power"):
        assert key in f.unidentifiable
    assert "speed_lag.tracker" not in f.unidentifiable


def test_a_known_delay_longer_than_the_episodes_is_searched_from_a_whole_episode() -> None:
    from anytime_learning.agents.defaults import default_strategies
    from anytime_learning.experiments.studies.diagnose import log_physics
    from anytime_learning.monitor.fitting import fit

    sc = physics_with(actuation_delay=E.ActuationDelay(2))
    sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, task=dataclasses.replace(sc.world.task, steps=3)))
    log = log_physics(sc, default_strategies(), 24, seed=65)
    ideal = sc.world.physics.ideal
    fixed = {"speed_lag": np.array([ideal.tracker.speed_time_constant, 0.5]), "actuation_delay": np.array([5.0]),
             "turn_rate_limit": np.array([ideal.tracker.max_turn_rate_deg, 60.0])}  # fmt: skip
    f = fit(log, ModelParams(), fixed, ["speed_lag", "turn_rate_limit", "actuation_delay"])
    assert f.values["actuation_delay"][0] == 2  # the truth, searched from 3: a delay no 3-step episode sees land
    assert f.ci["actuation_delay"][0][0] <= 2 <= f.ci["actuation_delay"][0][1]


def test_a_matrix_row_is_plain_json() -> None:
    """What ``anytime study-diagnosis`` writes line by line: typed results must not reach its ``json.dumps``."""
    from anytime_learning.experiments.studies.diagnosis_matrix import one

    row = one(({"drag": 0.1}, 3, False, None))
    again = json.loads(json.dumps(row))
    assert again["remaining_gap"]["one_step_rms"] == row["remaining_gap"]["one_step_rms"] and "drag" in again["named"]
