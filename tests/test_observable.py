"""The diagnosis from what a deployment records: poses through a noisy tracker with dropouts, the tracker's own
commands, readings and payoffs. Nothing privileged can reach it."""

import dataclasses

import numpy as np
import pytest

from anytime_learning.agents.defaults import default_strategies
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.config.schema import ConfigError, build
from anytime_learning.experiments.studies.diagnose import as_recorded, diagnose_log, diagnosis_strategies, log_physics
from anytime_learning.monitor.config import DiagnosisConfig, ObservationConfig
from anytime_learning.monitor.estimate import residuals
from anytime_learning.monitor.fitting import model_with
from anytime_learning.monitor.gap import floor_residuals, gap, rms
from anytime_learning.monitor.observation import ObservedLog, observe, privileged_fields
from anytime_learning.monitor.replay import EpisodeLog
from anytime_learning.world import effects as E
from anytime_learning.world.params import ModelParams

CURRENT = (-22.0, 31.0)  # in no table and no other test


def world(**effects) -> object:
    sc = load("normal")
    phys = dataclasses.replace(sc.world.physics, vehicle="ideal", effects=E.Effects(**effects))
    return dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=phys))


def true_model(current: tuple[float, float] | None = None) -> ModelParams:
    ideal = load("normal").world.physics.ideal
    values = {"speed_lag": np.array([ideal.tracker.speed_time_constant, ideal.target.speed_time_constant]),
              "turn_rate_limit": np.array([ideal.tracker.max_turn_rate_deg, ideal.target.max_turn_rate_deg])}  # fmt: skip
    if current is not None:
        values["current"] = np.array(current)
    return model_with(ModelParams(), values)


@pytest.fixture(scope="module")
def logged() -> tuple[object, EpisodeLog]:
    sc = world(current=E.Current(CURRENT))
    return sc, log_physics(sc, default_strategies(), 120, seed=3)


def test_a_recorded_log_has_no_field_for_anything_privileged() -> None:
    names = {f.name for f in dataclasses.fields(ObservedLog)}
    assert names.isdisjoint(privileged_fields()), names & set(privileged_fields())
    assert set(privileged_fields()) < {f.name for f in dataclasses.fields(EpisodeLog)}  # the list names real fields


def test_no_privileged_field_reaches_the_diagnosis(logged) -> None:
    """Garbage in every privileged field of the simulator's log leaves the observable diagnosis byte for byte the
    same: only the poses (through the tracker's noise) and the tracker's own records pass."""
    sc, log = logged
    rng = np.random.default_rng(0)
    poisoned = dataclasses.replace(
        log, turn_rate=rng.normal(size=log.turn_rate.shape), vel=rng.normal(size=log.vel.shape) * 1e3,
        cmd_heading=rng.normal(size=log.cmd_heading.shape), cmd_speed=rng.normal(size=log.cmd_speed.shape),
        detected=~log.detected, noise_u=rng.random(log.noise_u.shape),
    )  # fmt: skip
    cfg = dataclasses.replace(sc.diagnosis, episodes=log.n, candidates=("current", "drag"), bootstrap=0)
    strategies = default_strategies()
    a, _ = diagnose_log(sc, true_model(), log, strategies, cfg, seed=3)
    # and the world's own settings, which the diagnosis is given with the scenario, are garbage too
    other = dataclasses.replace(sc.world.physics, vehicle="boat", effects=E.Effects(drag=E.Drag(0.5)))
    blind = dataclasses.replace(sc, world=dataclasses.replace(sc.world, physics=other))
    b, _ = diagnose_log(blind, true_model(), poisoned, strategies, cfg, seed=3)
    assert a["mode"] == b["mode"] == "observable"
    assert a == b
    priv, _ = diagnose_log(sc, true_model(), log, strategies, dataclasses.replace(cfg, privileged=True), seed=3)
    assert priv["mode"] == "privileged" and priv != a


def test_the_right_model_leaves_the_measurement_noise_and_a_wrong_one_its_error(logged) -> None:
    _, log = logged
    exact = observe(log, ObservationConfig(0.0, 0.0, 1, 0.0), np.random.default_rng(1))
    noisy = observe(log, ObservationConfig(5.0, 1.0, 1, 0.05), np.random.default_rng(1))
    right, wrong = true_model(CURRENT), true_model()
    assert rms(residuals(exact, right)) < 1.0  # the model's own velocity, carried: no bias after the burn-in
    assert rms(residuals(exact, wrong)) > 10 * rms(residuals(exact, right))
    assert 3.0 < rms(residuals(noisy, right)) < 15.0 < rms(residuals(noisy, wrong))
    res = residuals(noisy, right)
    assert np.isnan(res[3:8]).all()  # the speeds and the target's motion: no deployment measures or commands them
    assert np.isfinite(res[:3]).mean() > 0.6 and np.isfinite(res[8]).any()


def test_the_floor_is_the_models_own_episodes_through_the_same_tracker(logged) -> None:
    sc, log = logged
    rec = observe(log, ObservationConfig(5.0, 1.0, 1, 0.05), np.random.default_rng(2))
    floor = floor_residuals(rec, default_strategies(), sc.world.task, sc.world.target, true_model(CURRENT),
                            rng=np.random.default_rng(4))  # fmt: skip
    here = residuals(rec, true_model(CURRENT))
    assert floor.shape == here.shape
    assert 0.7 < gap(floor) / gap(here) < 1.4  # the right model: its own episodes leave as much as the logged ones


def test_a_current_is_named_with_an_interval_that_holds_it_from_noisy_poses() -> None:
    sc = world(current=E.Current(CURRENT))
    strategies = diagnosis_strategies(DiagnosisConfig(), 8)
    log = log_physics(sc, strategies, 200, seed=8)
    cfg = dataclasses.replace(sc.diagnosis, episodes=200, bootstrap=0)
    r, _ = diagnose_log(sc, ModelParams(), log, strategies, cfg, seed=8)
    v = r["verdict"]
    assert set(v.effects) - {"speed_lag", "turn_rate_limit"} == {"current"} and v.explained, v.effects
    lo, hi = np.array(v.intervals["current"]).T
    assert ((lo <= CURRENT) & (np.array(CURRENT) <= hi)).all(), (lo, hi)
    assert hi[0] - lo[0] < 3.0  # and it says something: a current known to a few units
    lo_t, hi_t = r["task"]["after"]["ci"]
    assert lo_t <= r["task"]["after"]["gap"] <= hi_t


def test_the_same_seed_gives_the_same_record_and_another_seed_another(logged) -> None:
    sc, log = logged
    a, b, c = (as_recorded(sc, log, s) for s in (5, 5, 6))
    np.testing.assert_array_equal(a.pose, b.pose)
    assert not np.array_equal(a.pose, c.pose, equal_nan=True)
    missing = 1.0 - a.seen.mean()
    assert 0.02 < missing < 0.09  # the scenario's 5% dropouts


def test_every_other_pose_with_half_of_them_missing_still_diagnoses(logged) -> None:
    """Between measured poses the model goes on from its own prediction: a residual after a gap is of more steps."""
    _, log = logged
    from anytime_learning.monitor.estimate import estimate

    sparse = observe(log, ObservationConfig(5.0, 1.0, 2, 0.5), np.random.default_rng(3))
    counted = estimate(sparse, true_model(CURRENT)).counted
    assert (counted & ~sparse.seen[:-1, 0]).sum() == counted.sum() > 0  # every residual spans two steps or more
    right, wrong = residuals(sparse, true_model(CURRENT)), residuals(sparse, true_model())
    assert np.isfinite(right[:3]).sum() > 0.1 * right[:3].size
    assert gap(wrong) > 3 * gap(right)


@pytest.mark.parametrize("key,value", [("dropout", 0.95), ("position_sd", -1.0), ("pose_every", 0), ("heading_sd_deg", 91.0),
                                       ("heading_sd", 1.0)])  # fmt: skip
def test_a_bad_pose_tracker_is_a_one_line_error(key, value) -> None:
    with pytest.raises(ConfigError) as e:
        build(ObservationConfig, {key: value}, "s.yaml", "monitor.observation")
    msg = str(e.value)
    assert "\n" not in msg and "s.yaml" in msg and f"monitor.observation.{key}" in msg


@pytest.mark.parametrize("privileged", [False, True])
def test_the_model_monitor_in_the_loop_gets_what_the_deployment_recorded(monkeypatch, privileged) -> None:
    from anytime_learning.experiments.config.anytime import Segment
    from anytime_learning.experiments.loop.anytime import run
    from anytime_learning.monitor.model_monitor import ModelMonitor
    from tests.conftest import on_ideal

    seen: list[type] = []
    update = ModelMonitor.update

    def spy(self, episode, log, *a, **kw):
        seen.append(type(log))
        return update(self, episode, log, *a, **kw)

    monkeypatch.setattr(ModelMonitor, "update", spy)
    sc = on_ideal(load("table1"))
    ac = dataclasses.replace(sc.anytime, episodes=26, schedule=(Segment(1, 26, 250.0, 33.3, None),), block_eval_episodes=50,
                             record=False)  # fmt: skip
    sc = dataclasses.replace(sc, anytime=ac, diagnosis=dataclasses.replace(sc.diagnosis, privileged=privileged))
    r = run(sc, "anytime_model", 0)
    assert len(seen) == 26 and set(seen) == {EpisodeLog if privileged else ObservedLog}
    (cal,) = [f for f in r["model_fits"] if f["reason"] == "calibration"]  # and it calibrates from it
    assert {"speed_lag", "turn_rate_limit"} <= set(cal["effects"])


def test_a_record_with_no_motion_to_judge_is_a_one_line_error(tmp_path, logged) -> None:
    from anytime_learning.world.errors import InputError

    bad = tmp_path / "sparse.yaml"
    bad.write_text("extends: normal\nmonitor:\n  observation:\n    pose_every: 25\n")
    with pytest.raises(ConfigError, match="pose_every: 25 steps is more than an episode's 20"):
        load(str(bad))
    sc, log = logged
    empty = dataclasses.replace(sc, monitor=dataclasses.replace(sc.monitor, observation=ObservationConfig(5.0, 1.0, 20, 0.9)))
    cfg = dataclasses.replace(sc.diagnosis, episodes=log.n, candidates=("drag",), bootstrap=0)
    with pytest.raises(InputError, match="leaves no held-out step") as e:
        diagnose_log(empty, true_model(), log.subset(np.arange(8)), default_strategies(), cfg, seed=3)
    assert "\n" not in str(e.value)


def _reference_rows(obs: ObservedLog, model: ModelParams) -> np.ndarray:
    """The residual rows of a record in plain numpy, through the simulator log's own row function."""
    from anytime_learning.monitor.estimate import estimate
    from anytime_learning.monitor.replay import rows
    from anytime_learning.world.task import TRACKER, wrap_angle

    e = estimate(obs, model)
    measured = dataclasses.replace(e.log, pos=obs.pose[..., :2])
    res = rows(measured, e.pred, obs.pose[1:, ..., :2], obs.pose[1:, ..., 2], model)
    res[2] = wrap_angle(e.pred["heading"][:, TRACKER] - obs.pose[1:, TRACKER, :, 2]) * np.abs(obs.act_speed)
    res[:4][:, ~e.counted] = np.nan
    res[3] = np.nan
    res[4:8] = np.nan
    return res


@pytest.mark.parametrize("extensions", [{}, {"sensor_bias": [-120.0], "actuation_delay": [2.0], "drag": [0.2]}])
def test_the_compiled_rows_equal_the_simulator_logs_row_function_to_the_bit(logged, extensions) -> None:
    _, log = logged
    obs = observe(log, ObservationConfig(5.0, 1.0, 2, 0.2), np.random.default_rng(4))
    model = model_with(true_model(CURRENT), {k: np.array(v) for k, v in extensions.items()})
    got, want = residuals(obs, model), _reference_rows(obs, model)
    assert np.isfinite(got).sum() > 100
    np.testing.assert_array_equal(got, want)  # NaN where NaN, the same bits elsewhere
