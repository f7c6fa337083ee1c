"""The actuator effects of the kinematic model (what thrust, power, inertia and a rudder look like
kinematically): each keeps its own law, and each is fitted back, inside its interval, from episodes the
model played with it at values no scenario uses."""

import dataclasses

import numpy as np
import pytest

from anytime_learning.agents.defaults import default_strategies, random_strategy
from anytime_learning.experiments.runtime.build import decision_maker
from anytime_learning.monitor.fitting import SPACE, fit
from anytime_learning.monitor.replay import EpisodeLog
from anytime_learning.world import effects as E
from anytime_learning.world.model import KinematicModel
from anytime_learning.world.params import ModelParams
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import TRACKER, draw_noise, wrap_angle
from tests.conftest import Constant, replace


class Once(Constant):
    """Turns by ``turn`` at the first step only, then holds the heading it asked for."""

    def act(self, readings):
        turn = self.turn if readings.t == 0 else 0.0
        return np.full(self.n, turn), np.full(self.n, self.speed)


def play(normal, extensions: dict, policy, n: int = 100, p0: float = 0.0) -> dict:
    task = replace(normal.world.task, detection_p0=p0)
    model = KinematicModel(ModelParams(extensions=E.Extensions(**extensions)))
    noise = draw_noise(np.random.default_rng(0), n, task.steps)
    return rollout(model, policy, task, normal.world.target, noise, trace=True).trace.arrays()


def test_acceleration_is_bounded_by_thrust_then_power_and_braking_by_the_brake(normal) -> None:
    acc = E.AccelerationLimit(tracker=200.0, tracker_power=6e4, tracker_brake=150.0)
    a = play(normal, {"acceleration_limit": acc}, Constant(turn=0.0, speed=600.0))
    v = a["speed"][:, TRACKER]
    # from rest: a thrust-limited step, then a power-limited one (a <= P / v), never above either
    np.testing.assert_allclose(v[1], 200.0, rtol=1e-9)
    gain = np.diff(v[:4], axis=0)
    assert (gain[1] <= 6e4 / v[1] + 1e-6).all() and (gain[1] > 0.5 * 6e4 / v[2]).all()
    assert (np.diff(v, axis=0) >= -1e-9).all() and (v <= 600.0 + 1e-9).all()
    b = play(normal, {"acceleration_limit": acc}, Constant(turn=0.0, speed=0.0))
    # the target starts under way (N(250, 33)); the tracker at rest stays at rest; the target's own bounds are off
    assert (b["speed"][:, TRACKER] == 0.0).all()
    fast = play(normal, {"acceleration_limit": E.AccelerationLimit(tracker_brake=150.0)}, Constant(turn=0.0, speed=600.0))
    np.testing.assert_allclose(fast["speed"][1, TRACKER], 600.0, rtol=1e-9)  # no accel bound: met at once


def test_a_turn_accelerates_and_brakes_to_stop_on_the_command(normal) -> None:
    turn = E.TurnAcceleration(tracker_deg=120.0)
    a = play(normal, {"turn_acceleration": turn}, Constant(turn=np.deg2rad(90.0), speed=300.0))
    first = np.abs(wrap_angle(a["heading"][1, TRACKER] - a["heading"][0, TRACKER]))
    # from no turn rate, one step at 120 deg/step^2 turns at most 120/2 deg (less: the sub-steps start late)
    assert (np.rad2deg(first) <= 60.0 + 1e-6).all() and (np.rad2deg(first) > 30.0).all()
    rate = np.abs(np.rad2deg(a["turn_rate"][:, TRACKER]))
    assert (np.abs(np.diff(rate, axis=0)) <= 120.0 + 1e-6).all()
    # one command of 45 deg: the heading brakes in time and comes to rest near it (Once holds the heading it
    # reached after step 0, so what it asks later is what is left of the turn, never more)
    one = play(normal, {"turn_acceleration": turn}, Once(turn=np.deg2rad(45.0), speed=300.0))
    moved = np.rad2deg(wrap_angle(one["heading"][:, TRACKER] - one["heading"][0, TRACKER]))
    assert (moved <= 45.0 + 1.0).all() and np.abs(one["turn_rate"][-1, TRACKER]).max() < 1e-6


def test_no_way_no_turn_and_a_faster_body_turns_faster(normal) -> None:
    lim = E.SpeedTurnLimit(tracker_deg=10.0)
    rest = play(normal, {"speed_turn_limit": lim}, Constant(turn=np.deg2rad(90.0), speed=0.0))
    assert (rest["heading"][:, TRACKER] == rest["heading"][0, TRACKER]).all()
    for s in (100.0, 400.0):
        a = play(normal, {"speed_turn_limit": lim}, Constant(turn=np.deg2rad(90.0), speed=s))
        step = np.rad2deg(np.abs(wrap_angle(np.diff(a["heading"][:, TRACKER], axis=0))))
        assert step.max() <= 10.0 * s / 100.0 + 1e-6 and step[5:].min() > 0.9 * 10.0 * s / 100.0


def test_the_lag_slows_with_speed_when_its_time_constant_grows(normal) -> None:
    base = play(normal, {"speed_lag": E.SpeedLag(tracker=0.5)}, Constant(turn=0.0, speed=600.0))
    slow = play(normal, {"speed_lag": E.SpeedLag(tracker=0.5), "lag_by_speed": E.LagBySpeed(tracker=2.0)},
                Constant(turn=0.0, speed=600.0))  # fmt: skip
    vb, vs = base["speed"][1:4, TRACKER, 0], slow["speed"][1:4, TRACKER, 0]
    assert (vs < vb).all() and vs[2] > vs[0]
    # at low speed the two agree more closely than near the top: the time constant is 0.5 + 2 v / 1000
    assert vb[0] - vs[0] < (600 - vs[1]) - (600 - vb[1]) + 60.0


def test_at_their_maxima_the_bounds_are_off_to_the_bit(normal) -> None:
    p = Constant(turn=np.deg2rad(60.0), speed=450.0)
    ref = play(normal, {"speed_lag": E.SpeedLag(0.7, 0.3), "lateral_slip": E.LateralSlip(0.2)}, p)
    for name in E.ACTUATOR:
        fx = E.CATALOGUE[name]()  # every field at its default: no bound, no slope
        a = play(normal, {"speed_lag": E.SpeedLag(0.7, 0.3), "lateral_slip": E.LateralSlip(0.2), name: fx}, p)
        for k in ("pos", "heading"):
            np.testing.assert_allclose(a[k], ref[k], rtol=0, atol=1e-6, err_msg=name)


TRUTHS = [
    ("acceleration_limit", E.AccelerationLimit(tracker=260.0, tracker_power=5.5e4, tracker_brake=340.0, target=520.0,
                                               target_power=2.4e5, target_brake=60.0)),
    ("turn_acceleration", E.TurnAcceleration(tracker_deg=170.0, target_deg=230.0)),
    ("speed_turn_limit", E.SpeedTurnLimit(tracker_deg=17.0, target_deg=26.0)),
    ("lag_by_speed", E.LagBySpeed(tracker=1.3, target=0.7)),
]  # fmt: skip


@pytest.mark.parametrize("name,fx", TRUTHS, ids=[t[0] for t in TRUTHS])
def test_each_actuator_effect_is_fitted_back_inside_its_interval(normal, name, fx) -> None:
    under = {"speed_lag": E.SpeedLag(0.6, 0.4)}  # a lag under every effect, as the boat shows one
    model = ModelParams(extensions=E.Extensions(**under, **{name: fx}))
    rng = np.random.default_rng(11)
    strategies = default_strategies() + [random_strategy(rng, 24) for _ in range(3)]
    task, n = normal.world.task, 160
    group = np.arange(n) % len(strategies)
    dm = decision_maker(normal, strategies)
    noise = draw_noise(np.random.default_rng(12), n, task.steps)
    out = rollout(KinematicModel(model), dm.policy(group, task.steps), task, normal.world.target, noise, trace=True)
    log = EpisodeLog.from_rollout(out, group, noise.u)
    base = dataclasses.replace(model, extensions=E.Extensions())
    f = fit(log, base, {}, [name, "speed_lag"])
    truth = np.array([getattr(fx, p.name) for p in SPACE[name]])
    lo, hi = f.ci[name].T
    bound = truth >= np.array([p.hi for p in SPACE[name]])  # a bound at its maximum (off): nothing to fit
    assert f.unidentifiable == []  # every bound binds somewhere in these episodes
    np.testing.assert_allclose(f.values[name][~bound], truth[~bound], rtol=0.05)
    # noise-free data: the interval is as narrow as the rounding; it must still hold the truth
    slack = 1e-7 * np.abs(truth)
    assert ((lo - slack <= truth) & (truth <= hi + slack))[~bound].all(), (f.values[name], f.ci[name])
