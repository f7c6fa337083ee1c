"""The states a deployment never records, estimated by the model under test from the measured poses.

An :class:`~monitor.observation.ObservedLog` has poses, not velocities or turn rates. Smoothing the poses
would give each step's mean velocity, which is not the model's state: with a lag, the velocity a step ends
with is not the one it averaged. So the model itself is the estimator (a prediction-error method): it steps
from each measured pose with its own velocity, turn rate and last command, carried from the step before,
and its residual is its prediction less the next measured pose (where a pose is missing, it goes on from its
own prediction: the residual after a gap is of more than one step). A right model then leaves only the
measurement noise; a wrong one, its error. The velocity starts as the mean between the first two measured
poses, so the first ``BURN_IN`` steps after that are not counted.

Only the tracker is predicted: the target's commands are its own intentions, which no deployment records.
The target enters through the range reading (the tracker's sensor against both measured poses) and through
the floor and the task gap, which play whole episodes (:mod:`monitor.gap`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.effects import delay_steps, range_bias
from ..world.model import KinematicModel
from ..world.params import ModelParams
from ..world.pose_replay import pose_rows, replay_poses
from ..world.task import TARGET, TRACKER, wrap_angle
from .observation import ObservedLog
from .replay import VARIABLES, EpisodeLog, open_loop, state_residuals

BURN_IN = 4  # steps after the velocity's start whose residuals the start's error still shapes


@dataclass(frozen=True)
class _Replay:
    """What the compiled estimator returns for the tracker (see :func:`~world.pose_replay.replay_poses`)."""

    states: np.ndarray  # (T+1, N, 6) x, y, heading, ground velocity, turn rate each step starts with
    pred: np.ndarray  # (T, N, 4) the step's prediction: x, y, heading, ground speed
    cmd: np.ndarray  # (T, N, 2) the heading and speed commanded
    start: np.ndarray  # (N,) the step the velocity started at, -1 if never
    counted: np.ndarray  # (T, N) past the burn-in, of a measured pose


@dataclass(frozen=True)
class Estimate:
    """The model's estimate of one observed log's states, and its one-step predictions."""

    log: EpisodeLog  # the states each step starts with (measured poses where seen, else the model's own)
    pred: dict[str, np.ndarray]  # one-step predictions from them, as replay.one_step gives
    counted: np.ndarray  # (T, N) the tracker's predictions that count: past the burn-in, of a measured pose
    replay: _Replay


def _replay(obs: ObservedLog, model: ModelParams) -> _Replay:
    t_n, n = obs.steps, obs.n
    world = KinematicModel(model)
    wx, wy = world.water[TRACKER]
    seen = obs.seen
    st, p = np.empty((t_n + 1, n, 6)), np.empty((t_n, n, 4))
    cmd, start = np.empty((t_n, n, 2)), np.empty(n, np.int64)
    replay_poses(np.ascontiguousarray(obs.pose[:, TRACKER]), np.ascontiguousarray(seen[:, TRACKER]), obs.act_turn,
                 obs.act_speed, delay_steps(model.extensions), wx, wy, world.tables[0, TRACKER], st, p, cmd, start)  # fmt: skip
    begun = np.where(start >= 0, start, t_n + 1)
    burn = min(BURN_IN, max(t_n - 3, 0))  # episodes of a few steps: the start's error is kept, not the whole episode lost
    counted = (np.arange(t_n)[:, None] >= begun[None, :] + burn) & seen[1:, TRACKER]
    return _Replay(st, p, cmd, start, counted)


def estimate(obs: ObservedLog, model: ModelParams) -> Estimate:
    """Run the model over the observed episodes, resetting the tracker's pose to each measured one. The target's
    states are its measured poses and their differences (nothing predicts it)."""
    t_n, n = obs.steps, obs.n
    r = _replay(obs, model)
    st, p, cmd, meas = r.states, r.pred, r.cmd, obs.pose
    pos, heading = meas[..., :2].copy(), meas[..., 2].copy()
    pos[:, TRACKER], heading[:, TRACKER] = st[..., :2], st[..., 2]
    vel = np.full((t_n + 1, 2, n, 2), np.nan)
    turn = np.zeros((t_n + 1, 2, n))
    vel[:-1, TARGET] = meas[1:, TARGET, :, :2] - meas[:-1, TARGET, :, :2]
    turn[:-1, TARGET] = np.nan_to_num(wrap_angle(meas[1:, TARGET, :, 2] - meas[:-1, TARGET, :, 2]))
    vel[:, TRACKER], turn[:, TRACKER] = st[..., 3:5], st[..., 5]
    pred = {"pos": np.full((t_n, 2, n, 2), np.nan), "heading": np.full((t_n, 2, n), np.nan), "speed": np.full((t_n, 2, n), np.nan)}
    pred["pos"][:, TRACKER], pred["heading"][:, TRACKER], pred["speed"][:, TRACKER] = p[..., :2], p[..., 2], p[..., 3]
    cmd_h, cmd_s = np.full((t_n, 2, n), np.nan), np.full((t_n, 2, n), np.nan)
    cmd_h[:, TRACKER], cmd_s[:, TRACKER] = cmd[..., 0], cmd[..., 1]
    est = EpisodeLog(
        pos=pos, heading=heading, turn_rate=turn, vel=vel, act_turn=obs.act_turn, act_speed=obs.act_speed,
        cmd_heading=cmd_h, cmd_speed=cmd_s, detected=np.zeros((t_n, n), bool), read_range=obs.read_range,
        payoff=obs.payoff, strategy=obs.strategy, noise_u=np.zeros((n, 0)),
    )  # fmt: skip
    return Estimate(est, pred, r.counted, r)


def residuals(log: EpisodeLog | ObservedLog, model: ModelParams) -> np.ndarray:
    """(variables, T, N) the one-step residuals of ``model`` (see :func:`~monitor.replay.state_residuals`): from the
    simulator's true states, or from a deployment's record through the model's own estimates."""
    return observed_residuals(log, model) if isinstance(log, ObservedLog) else state_residuals(log, model)


def observed_residuals(obs: ObservedLog, model: ModelParams, e: Estimate | None = None) -> np.ndarray:
    """(variables, T, N) the tracker's one-step residuals against the next measured pose, and the range reading's
    against both measured poses; NaN for the target's motion, the speeds (no deployment measures them) and every
    transition that does not count. ``e``: the model's estimate of ``obs``, where the caller has it already.

    The heading error is weighted by the speed the tracker commanded (a record), not by the model's own estimate
    of it: a fit must not shrink the row by predicting a slower tracker. The rows are those of
    :func:`~monitor.replay.rows`, computed in one compiled pass (``tests/test_observable.py`` holds them equal)."""
    r = _replay(obs, model) if e is None else e.replay
    out = np.empty((len(VARIABLES), obs.steps, obs.n))
    pose_rows(np.ascontiguousarray(obs.pose[:, TRACKER]), np.ascontiguousarray(obs.pose[:, TARGET]), r.states,
              r.pred, obs.act_speed, obs.read_range, range_bias(model.extensions) + model.residual.range_reading,
              r.counted, out)  # fmt: skip
    return out


def observed_k_step(obs: ObservedLog, model: ModelParams, k: int) -> np.ndarray:
    """(1, starts, N) the tracker's divergence from its measured pose after ``k`` open-loop steps from each
    estimated start state (NaN where the pose is not measured)."""
    e = estimate(obs, model)
    k = min(k, obs.steps)
    starts = np.arange(0, obs.steps - k + 1)
    end = open_loop(e.log, model, starts, k)[-1][TRACKER]  # (starts x N, 2)
    true = obs.pose[starts + k, TRACKER, :, :2].reshape(len(starts) * obs.n, 2)
    ok = np.repeat((starts[:, None] >= np.argmax(e.counted, axis=0)[None, :]), 1, axis=0).reshape(-1)
    d = np.where(ok, np.hypot(*(end - true).T), np.nan)
    return d.reshape(1, len(starts), obs.n)


def states(log: EpisodeLog | ObservedLog, model: ModelParams) -> EpisodeLog:
    """The states each step starts with: the simulator's own, or the model's estimates from a deployment's poses."""
    return estimate(log, model).log if isinstance(log, ObservedLog) else log
