"""Each catalogue effect moves trajectories in the expected direction, in both worlds."""

import numpy as np
import pytest

from anytime_learning.experiments.runtime.build import make_world
from anytime_learning.world import effects as E
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import TARGET, TRACKER, draw_noise, wrap_angle
from tests.conftest import Constant, replace


def run(normal, world, effects, policy, p0=0.0):
    w = normal.world
    if world == "physics":
        w = replace(w, physics=replace(w.physics, effects=E.Effects(**effects)))
    else:
        w = replace(w, model=replace(w.model, extensions=E.Extensions(**effects)))
    sc = replace(normal, world=w)
    task = replace(w.task, detection_p0=p0)  # no detection: the flight would swamp the effect
    noise = draw_noise(np.random.default_rng(0), 200, task.steps)
    return rollout(make_world(sc, world), policy, task, w.target, noise, trace=True).trace.arrays()


def drift(a):
    return (a["pos"][-1] - a["pos"][0]).mean(axis=1)  # (agent, xy)


def slide_angle(a, agent):
    d = np.diff(a["pos"][:, agent], axis=0)
    return np.abs(wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - a["heading"][1:, agent])).mean()


WORLDS = ["physics", "model"]


@pytest.mark.parametrize("world", WORLDS)
def test_current_drifts_both_agents(normal, world) -> None:
    p = Constant(speed=0.0)
    base, cur = run(normal, world, {}, p), run(normal, world, {"current": E.Current((0.0, 100.0))}, p)
    shift = drift(cur) - drift(base)
    np.testing.assert_allclose(shift[TRACKER], [0.0, 2000.0], atol=1.0)
    np.testing.assert_allclose(shift[TARGET], [0.0, 2000.0], atol=100.0)


@pytest.mark.parametrize("world", WORLDS)
def test_drag_lowers_top_speed(normal, world) -> None:
    p = Constant(speed=600.0)
    lag = {} if world == "physics" else {"speed_lag": E.SpeedLag(1.0, 0.5)}  # drag acts against a lag
    base, drag = run(normal, world, lag, p), run(normal, world, {"drag": E.Drag(0.2), **lag}, p)
    v0, v1 = base["speed"][-1, TRACKER].mean(), drag["speed"][-1, TRACKER].mean()
    assert v1 < 0.9 * v0 and v1 > 0.4 * v0, (v0, v1)


@pytest.mark.parametrize("world", WORLDS)
def test_actuation_delay_postpones_the_response(normal, world) -> None:
    p = Constant(speed=600.0)
    base, late = run(normal, world, {}, p), run(normal, world, {"actuation_delay": E.ActuationDelay(3)}, p)
    assert base["speed"][2, TRACKER].min() > 300.0
    assert late["speed"][: 3 + 1, TRACKER].max() == 0.0  # still at rest until the first command lands
    assert late["speed"][-1, TRACKER].mean() > 300.0


@pytest.mark.parametrize("world", WORLDS)
def test_lateral_slip_lets_velocity_lag_the_heading(normal, world) -> None:
    p = Constant(turn=np.deg2rad(45), speed=450.0)
    base, slip = run(normal, world, {}, p), run(normal, world, {"lateral_slip": E.LateralSlip(0.8)}, p)
    assert slide_angle(slip, TRACKER) > slide_angle(base, TRACKER) + np.deg2rad(5)


@pytest.mark.parametrize("world", WORLDS)
def test_sensor_bias_shifts_the_range_reading(normal, world) -> None:
    p = Constant(speed=300.0)
    a = run(normal, world, {"sensor_bias": E.SensorBias(300.0)}, p)
    d = a["pos"][:-1, TARGET] - a["pos"][:-1, TRACKER]
    true = np.hypot(d[..., 0], d[..., 1])
    ok = np.isfinite(a["read_range"])
    assert abs((a["read_range"] - true)[ok].mean() - 300.0) < 15.0


def test_model_speed_lag_and_turn_rate_limit_bound_the_response(normal) -> None:
    lag = run(normal, "model", {"speed_lag": E.SpeedLag(tracker=1.0, target=0.5)}, Constant(turn=0.0, speed=600.0))
    # after one step of a first-order lag with tau = 1, speed = 600 (1 - e^-1), sub-steps or not
    np.testing.assert_allclose(lag["speed"][1, TRACKER], 600 * (1 - np.exp(-1)), rtol=1e-9)
    p = Constant(turn=np.deg2rad(90), speed=600.0)
    lim = run(normal, "model", {"turn_rate_limit": E.TurnRateLimit(tracker_deg=30.0, target_deg=60.0)}, p)
    turn = np.abs(wrap_angle(np.diff(lim["heading"][:, TRACKER], axis=0)))
    assert turn.max() <= np.deg2rad(30.0) + 1e-9 and turn.max() > np.deg2rad(29.0)
    # from rest the first sub-step still has the old turn rate (none), as in the physics engine: 7/8 of the limit
    np.testing.assert_allclose(turn[0], np.deg2rad(30.0 * 7 / 8), rtol=1e-9)


def test_the_ideal_vehicle_s_limits_match_their_settings(ideal) -> None:
    p = Constant(turn=np.deg2rad(90), speed=600.0)
    a = run(ideal, "physics", {}, p)
    turn = np.abs(wrap_angle(np.diff(a["heading"][:, TRACKER], axis=0)))
    assert turn.max() <= np.deg2rad(ideal.world.physics.ideal.tracker.max_turn_rate_deg) * 1.01
    assert a["speed"][1, TRACKER].max() < 600.0 * 0.8  # speed lags the command
