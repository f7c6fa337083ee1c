"""What a deployment records of an episode, and nothing more.

A deployed tracker knows its own commands, its own sensor readings and its payoff. Of both bodies it has at
best the poses an external tracker measures (motion capture, GPS, a camera): with noise, at a rate, with
dropouts. :class:`ObservedLog` holds exactly that. It has no field for the target's commands, the true
velocities and turn rates, detection, or the episode's random draws, so nothing privileged can reach a
diagnosis that is given one (:mod:`monitor.estimate` works from it alone).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.task import wrap_angle
from .config import ObservationConfig

# The fields of an ObservedLog, and the episode axis of each (to split and join logs).
_EPISODE_AXIS = {"pose": 2, "act_turn": 1, "act_speed": 1, "read_range": 1, "payoff": 0, "strategy": 0}


class Episodes:
    """Logs of episodes side by side, time-major: both a simulator's log and a deployment's record have
    the tracker's commands as ``act_turn`` (T, N)."""

    act_turn: np.ndarray

    @property
    def steps(self) -> int:
        return self.act_turn.shape[0]

    @property
    def n(self) -> int:
        return self.act_turn.shape[1]


@dataclass(frozen=True)
class ObservedLog(Episodes):
    """Observable episodes, time-major. ``pose`` is NaN where the tracker measured nothing."""

    pose: np.ndarray  # (T+1, 2, N, 3): x, y, heading of both agents, as measured
    act_turn: np.ndarray  # (T, N) the tracker's own command (relative turn)
    act_speed: np.ndarray  # (T, N)
    read_range: np.ndarray  # (T, N) the tracker's range reading at the start of step t (NaN: out of range)
    payoff: np.ndarray  # (N,)
    strategy: np.ndarray  # (N,) which of the deployment's strategies played
    observation: ObservationConfig = ObservationConfig()  # the measurement's specification, as its maker states it

    @property
    def seen(self) -> np.ndarray:
        """(T+1, 2, N) whether each agent's pose was measured at each step."""
        return np.isfinite(self.pose[..., 0])

    def subset(self, idx: np.ndarray) -> ObservedLog:
        kw = {k: np.take(getattr(self, k), idx, axis=ax) for k, ax in _EPISODE_AXIS.items()}
        return ObservedLog(**kw, observation=self.observation)

    @classmethod
    def concat(cls, logs: list[ObservedLog]) -> ObservedLog:
        kw = {k: np.concatenate([getattr(lg, k) for lg in logs], axis=ax) for k, ax in _EPISODE_AXIS.items()}
        return cls(**kw, observation=logs[0].observation)


def observe(log: object, config: ObservationConfig, rng: np.random.Generator) -> ObservedLog:
    """A logged episode (:class:`~monitor.replay.EpisodeLog`) as a deployment would have recorded it: poses of
    both agents through ``config``'s tracker, the tracker's own commands, readings and payoffs; nothing else."""
    pos, heading = np.asarray(log.pos, float), np.asarray(log.heading, float)
    shape = heading.shape  # (T+1, 2, N)
    pose = np.empty((*shape, 3))
    pose[..., :2] = pos + rng.normal(0.0, config.position_sd, (*shape, 2)) if config.position_sd else pos
    noise_h = rng.normal(0.0, np.deg2rad(config.heading_sd_deg), shape) if config.heading_sd_deg else 0.0
    pose[..., 2] = wrap_angle(heading + noise_h)
    missing = rng.random(shape) < config.dropout
    missing |= (np.arange(shape[0]) % config.pose_every != 0)[:, None, None]
    pose[missing] = np.nan
    return ObservedLog(pose=pose, act_turn=np.array(log.act_turn, float), act_speed=np.array(log.act_speed, float),
                       read_range=np.array(log.read_range, float), payoff=np.array(log.payoff, float),
                       strategy=np.array(log.strategy), observation=config)  # fmt: skip


def privileged_fields() -> tuple[str, ...]:
    """What an :class:`ObservedLog` leaves out of the simulator's log (a test holds that none has a field here)."""
    return ("pos", "heading", "turn_rate", "vel", "cmd_heading", "cmd_speed", "detected", "noise_u")
