"""Replay of logged physics episodes through a kinematic model, one step or k steps ahead.

The diagnosis sees only an :class:`EpisodeLog` (true states, observations and actions of both
agents) and the task's definition; never the physics world's configuration.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..world.effects import delay_steps, range_bias
from ..world.model import KinematicModel
from ..world.params import ModelParams, TaskParams
from ..world.rollout import Outcome
from ..world.task import TARGET, TRACKER, tracker_headings, wrap_angle
from .observation import Episodes

AGENTS = ("tracker", "target")
MOTION = ("along_track", "cross_track", "heading", "speed")
VARIABLES = tuple(f"{a}.{v}" for a in AGENTS for v in MOTION) + ("tracker.range_reading",)


@dataclass(frozen=True)
class EpisodeLog(Episodes):
    """Logged episodes; time-major arrays as in ``Trace.arrays()`` plus per-episode labels."""

    pos: np.ndarray  # (T+1, 2, N, 2)
    heading: np.ndarray  # (T+1, 2, N)
    turn_rate: np.ndarray  # (T+1, 2, N) angular velocity, rad per step
    vel: np.ndarray  # (T+1, 2, N, 2)
    act_turn: np.ndarray  # (T, N) the tracker's policy output
    act_speed: np.ndarray  # (T, N)
    cmd_heading: np.ndarray  # (T, 2, N) the target's row is its own (task-defined) command
    cmd_speed: np.ndarray  # (T, 2, N)
    detected: np.ndarray  # (T, N) after step t
    read_range: np.ndarray  # (T, N) range reading at the start of step t
    payoff: np.ndarray  # (N,)
    strategy: np.ndarray  # (N,) index of the strategy that played
    noise_u: np.ndarray  # (N, K) the episode's uniforms (to replay whole episodes in the model)

    @classmethod
    def from_rollout(cls, out: Outcome, strategy: np.ndarray, noise_u: np.ndarray) -> EpisodeLog:
        """The log of a traced rollout (``rollout(..., trace=True)``) in either world."""
        return cls.from_arrays({**out.trace.arrays(), "payoff": out.payoff}, strategy, noise_u)

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], strategy: np.ndarray, noise_u: np.ndarray) -> EpisodeLog:
        """The log of ``Trace.arrays()`` with the payoffs under ``"payoff"``."""
        return cls(
            pos=a["pos"], heading=a["heading"], turn_rate=a["turn_rate"], vel=a["vel"], act_turn=a["act_turn"],
            act_speed=a["act_speed"], cmd_heading=a["cmd_heading"], cmd_speed=a["cmd_speed"], detected=a["detected"],
            read_range=a["read_range"], payoff=a["payoff"], strategy=np.asarray(strategy), noise_u=noise_u,
        )  # fmt: skip

    @classmethod
    def concat(cls, logs: list[EpisodeLog]) -> EpisodeLog:
        """Episodes of several logs side by side (in order)."""
        kw = {}
        for f in dataclasses.fields(cls):
            parts = [getattr(lg, f.name) for lg in logs]
            axis = 0 if f.name in ("payoff", "strategy", "noise_u") else (1 if parts[0].ndim == 2 else 2)  # the episode axis
            kw[f.name] = np.concatenate(parts, axis=axis)
        return cls(**kw)

    def subset(self, idx: np.ndarray) -> EpisodeLog:
        return EpisodeLog(
            self.pos[:, :, idx], self.heading[:, :, idx], self.turn_rate[:, :, idx], self.vel[:, :, idx], self.act_turn[:, idx],
            self.act_speed[:, idx], self.cmd_heading[:, :, idx], self.cmd_speed[:, :, idx], self.detected[:, idx],
            self.read_range[:, idx], self.payoff[idx], self.strategy[idx], self.noise_u[idx],
        )  # fmt: skip


def applied_commands(log: EpisodeLog, delay: int, current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commanded (heading, speed) of both agents per step (T, 2, N), as a model with ``delay`` applies them. Until
    the first command lands the tracker holds its speed through the water (as the episode loop does): its ground
    speed less ``current``, the water's velocity as the model has it (:attr:`KinematicModel.water`)."""
    turn, spd = log.act_turn, log.act_speed
    speed_now = np.hypot(log.vel[:-1, TRACKER, :, 0] - current[0], log.vel[:-1, TRACKER, :, 1] - current[1])
    d = min(delay, log.steps)  # a delay of a whole episode or more: no command takes effect in it
    if d:
        turn = np.concatenate([np.zeros((d, log.n)), turn[: log.steps - d]])
        spd = np.concatenate([speed_now[:d], spd[: log.steps - d]])
    h = log.cmd_heading.copy()
    s = log.cmd_speed.copy()
    h[:, TRACKER] = tracker_headings(log.heading[:-1, TRACKER], turn)
    s[:, TRACKER] = spd
    return h, s


def previous_commands(log: EpisodeLog, h: np.ndarray, s: np.ndarray, depth: int = 1) -> np.ndarray:
    """(T, 2, N, depth, 2): the (turn, speed) each agent was commanded ``depth`` steps before to the step before
    (oldest first, as the model keeps them: ``world.model.step_kept``; the turn from the heading of the time), from
    the applied commands ``h``, ``s`` (:func:`applied_commands`); before the first step no turn at its own speed,
    as the model starts."""
    ground = np.hypot(log.vel[0, ..., 0], log.vel[0, ..., 1])
    first = np.stack([np.zeros_like(ground), ground], axis=-1)  # (2, N, 2)
    asked = np.stack([wrap_angle(h - log.heading[:-1]), s], axis=-1)
    given = np.concatenate([np.broadcast_to(first, (depth, *first.shape)), asked])
    out = np.empty((*h.shape, depth, 2))
    for j in range(depth):  # slot j: the command depth - j steps before
        out[..., j, :] = given[j : j + h.shape[0]]
    return out


def one_step(log: EpisodeLog, model: ModelParams) -> dict[str, np.ndarray]:
    """Every logged transition pushed through the model from the true state with the true action.

    Returns predicted positions (T, 2, N, 2), headings and ground speeds (T, 2, N).
    """
    t_n, n = log.steps, log.n
    world = KinematicModel(model)
    # (T, 2, N, ...) -> (2, T*N, ...)
    state = lambda a: np.swapaxes(a, 0, 1).reshape(2, t_n * n, *a.shape[3:])
    h, s = applied_commands(log, delay_steps(model.extensions), world.water[TRACKER])
    prev = state(previous_commands(log, h, s, world.depth)) if model.residual.any else None
    world.set_state(state(log.pos[:-1]), state(log.heading[:-1]), state(log.vel[:-1]), state(log.turn_rate[:-1]), prev)
    world.move(state(h), state(s))
    back = lambda a: np.swapaxes(a.reshape(2, t_n, n, *a.shape[2:]), 0, 1)
    v = world.vel
    return {"pos": back(world.pos), "heading": back(world.heading), "speed": back(np.hypot(v[..., 0], v[..., 1]))}


def state_residuals(log: EpisodeLog, model: ModelParams) -> np.ndarray:
    """(variables, T, N) one-step residuals in distance units (NaN where undefined).

    Position errors are split along and across the agent's true heading; the heading error is
    weighted by the true speed (the sideways distance it would cost in one step); the range
    reading's residual is the reading minus the model's reading (true range plus bias, at least 0).
    From the simulator's true states; a deployment's record has none (``monitor.estimate.residuals``
    takes either).
    """
    return rows(log, one_step(log, model), log.pos[1:], log.heading[1:], model)


def rows(log: EpisodeLog, p: dict[str, np.ndarray], true_pos: np.ndarray, true_heading: np.ndarray,
         model: ModelParams) -> np.ndarray:  # fmt: skip
    """The residual rows of predictions ``p`` (as :func:`one_step` gives) against the poses that followed, in the
    frame of the headings ``log`` starts each step with; the range reading against the range between ``log``'s
    positions."""
    err = p["pos"] - true_pos  # (T, 2, N, 2)
    hd = log.heading[:-1]
    c, s = np.cos(hd), np.sin(hd)
    along = err[..., 0] * c + err[..., 1] * s
    cross = -err[..., 0] * s + err[..., 1] * c
    v1 = np.hypot(log.vel[1:, ..., 0], log.vel[1:, ..., 1])
    head = wrap_angle(p["heading"] - true_heading) * v1
    spd = p["speed"] - v1
    d = log.pos[:-1, TARGET] - log.pos[:-1, TRACKER]
    dist = np.hypot(d[..., 0], d[..., 1])
    bias = range_bias(model.extensions) + model.residual.range_reading
    reading = np.maximum(dist + bias, 0.0)  # the sensor reads no less than 0
    rr = np.where(np.isfinite(log.read_range), log.read_range - reading, np.nan)
    out = [x[:, a] for a in range(2) for x in (along, cross, head, spd)]
    return np.stack([*out, rr])


def open_loop(log: EpisodeLog, model: ModelParams, starts: np.ndarray, k: int) -> np.ndarray:
    """Positions (k+1, 2, starts x N, 2) of the model run ``k`` steps open loop from each true start state.

    Open loop: the tracker turns by the logged turn from the model's own heading, both agents
    get the logged speeds, the target the logged (task-defined) commands.
    """
    n = log.n
    world = KinematicModel(model)
    h_all, s_all = applied_commands(log, delay_steps(model.extensions), world.water[TRACKER])
    m = len(starts) * n
    st = lambda a: np.swapaxes(a[starts], 0, 1).reshape(2, m, *a.shape[3:])
    prev = st(previous_commands(log, h_all, s_all, world.depth)) if model.residual.any else None
    world.set_state(st(log.pos), st(log.heading), st(log.vel), st(log.turn_rate), prev)
    out = [world.pos.copy()]
    for j in range(k):
        idx = starts + j
        h = np.swapaxes(h_all[idx], 0, 1).reshape(2, m)
        turn = h[TRACKER] - np.swapaxes(log.heading[idx], 0, 1).reshape(2, m)[TRACKER]
        h[TRACKER] = tracker_headings(world.heading[TRACKER], turn)
        world.move(h, np.swapaxes(s_all[idx], 0, 1).reshape(2, m))
        out.append(world.pos.copy())
    return np.stack(out)


def k_step(log: EpisodeLog, model: ModelParams, k: int) -> np.ndarray:
    """(2, starts, N) position divergence after ``k`` open-loop steps from each true start state."""
    k = min(k, log.steps)  # an episode shorter than k: its whole length
    starts = np.arange(0, log.steps - k + 1)
    end = open_loop(log, model, starts, k)[-1]
    true = np.swapaxes(log.pos[starts + k], 0, 1).reshape(2, len(starts) * log.n, 2)
    e = end - true
    return np.hypot(e[..., 0], e[..., 1]).reshape(2, len(starts), log.n)


def situations(log: EpisodeLog, task: TaskParams) -> dict[str, np.ndarray]:
    """Per (agent, T, N): the level of each situation factor, as small integer codes."""
    h_cmd = log.cmd_heading.copy()
    h_cmd[:, TRACKER] = tracker_headings(log.heading[:-1, TRACKER], log.act_turn)
    turn = np.abs(np.rad2deg(wrap_angle(h_cmd - log.heading[:-1])))  # (T, 2, N)
    v0 = np.hypot(log.vel[:-1, ..., 0], log.vel[:-1, ..., 1])
    s_cmd = log.cmd_speed.copy()
    s_cmd[:, TRACKER] = log.act_speed
    dv = np.abs(s_cmd - v0)
    d = log.pos[:-1, TARGET] - log.pos[:-1, TRACKER]
    dist = np.broadcast_to(np.hypot(d[..., 0], d[..., 1])[:, None], turn.shape)
    fleeing = np.zeros_like(log.detected)
    fleeing[1:] = log.detected[:-1]
    fleeing = np.broadcast_to(fleeing[:, None], turn.shape)
    t = np.broadcast_to(np.arange(log.steps)[:, None, None], turn.shape)
    return {
        "turn": np.digitize(turn, [10.0, 30.0, 60.0]),
        "speed_change": np.digitize(dv, [50.0, 200.0]),
        "speed_level": np.digitize(v0, [200.0, 450.0]),
        "proximity": np.where(fleeing, 2, np.where(dist < task.detection_radius, 1, 0)),
        "time": np.digitize(t, [5, 15]),
    }


LEVELS = {
    "turn": ("straight", "soft", "medium", "hard"),
    "speed_change": ("steady", "change", "big_change"),
    "speed_level": ("slow", "medium", "fast"),
    "proximity": ("far", "near_detection", "fleeing"),
    "time": ("early", "mid", "late"),
}
