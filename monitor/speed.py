"""The paper's monitor (section 3): it tests the target's speed, and optionally its turns [RG94], in what the
execution system observes, against the learner's model, and on a change proposes the observed law in a
restart notice. It sees only what one executed episode showed (:class:`Observation`), never the world's settings.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..world.params import ModelParams, TargetSpeed, TaskParams
from .config import MonitorConfig
from .detectors import Detector, GLRGaussian
from .drift import GaussianMonitor
from .observation import ObservedLog
from .replay import EpisodeLog


@dataclass(frozen=True)
class Observation:
    """What one executed episode showed the execution system."""

    episode: int
    payoff: float
    speeds: np.ndarray  # target speed samples
    turns: np.ndarray  # target turn samples (deg)
    trace: dict[str, np.ndarray]  # Trace.arrays() of the episode, and its "payoff" (1,)
    log: EpisodeLog | ObservedLog  # the same episode as the diagnosis reads it: what the deployment recorded


@dataclass(frozen=True)
class RestartNotice:
    """What the monitors send the learner: the model's new parameters (None: unchanged)."""

    episode: int
    target: TargetSpeed
    task: TaskParams | None = None
    model: ModelParams | None = None
    reason: str = "speed"


# ``monitor.detector`` -> the speed's detector, from the monitor's settings and the model's law.
DETECTORS: dict[str, Callable[[MonitorConfig, float, float], Detector]] = {
    "paper": lambda c, mean, sd: GaussianMonitor(mean, sd, c.window, c.alpha, c.test_every),
    "glr": lambda c, mean, sd: GLRGaussian(mean, sd, threshold=c.glr_threshold),
}


class SpeedMonitor:
    """The paper's monitor: tests the target's speed (and, optionally, its turns [RG94]) against the
    model's parameters and, on a change, proposes the observed ones."""

    def __init__(self, config: MonitorConfig, target: TargetSpeed, task: TaskParams) -> None:
        self.config = config
        self.speed: Detector = DETECTORS[config.detector](config, target.mean, target.sd)
        self.refinement: TargetSpeed | None = None  # set when an update refined the law without a change
        self._turn_noise = turn_noise_sd(task)
        self.turn = GaussianMonitor(0.0, math.hypot(task.target_max_turn_deg / math.sqrt(3.0), self._turn_noise),
                                    config.window, config.alpha, config.test_every)  # fmt: skip

    def update(self, obs: Observation, task: TaskParams) -> RestartNotice | None:
        changed = False
        self.refinement = None
        refined = False
        if self.config.speed:
            for x in obs.speeds:
                changed |= self.speed.update(x).change_detected
                refined |= self.speed.refined
        if refined and not changed:
            self.refinement = TargetSpeed(self.speed.mean, max(self.speed.sd, 0.0))
        if self.config.turn:
            for x in obs.turns:
                changed |= self.turn.update(x).change_detected
        if not changed:
            return None
        new_task = None
        if self.config.turn:  # a turn uniform in +- m has sd m / sqrt(3), seen through the sensing noise
            sd = math.sqrt(max(self.turn.sd**2 - self._turn_noise**2, 0.0))
            new_task = replace(task, target_max_turn_deg=min(180.0, sd * math.sqrt(3.0)))
        return RestartNotice(obs.episode, TargetSpeed(self.speed.mean, max(self.speed.sd, 0.0)), new_task)


def turn_noise_sd(task: TaskParams) -> float:
    """The sd (deg) that sensing adds to a turn sample: the difference of two relative-heading readings,
    each with Gaussian noise and, with probability ``sector_error_p``, a 45-degree sector error.

    >>> round(turn_noise_sd(TaskParams()), 2)  # 3 deg noise, 5% sector errors
    14.85
    """
    s = task.sensors
    return math.sqrt(2.0 * (s.angle_sd_deg**2 + s.sector_error_p * 45.0**2))
