"""The monitors' settings (``monitor:`` in a scenario)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.effects import CANDIDATES
from ..world.fields import bounded, documented, one_of


@dataclass(frozen=True)
class ObservationConfig:
    """The external pose tracker of a deployment (``monitor.observation:`` in a scenario)."""

    position_sd: float = bounded(5.0, 0.0, 1e4, doc="pose noise, distance units")
    heading_sd_deg: float = bounded(1.0, 0.0, 90.0)
    pose_every: int = bounded(1, 1, 100, doc="a pose every this many decision steps")
    dropout: float = bounded(0.05, 0.0, 0.9, doc="chance a pose is missing")


@dataclass(frozen=True)
class DiagnosisConfig:
    """How ``anytime diagnose`` (and the model monitor) log, fit and select (``diagnosis:`` in a scenario)."""

    candidates: tuple[str, ...] = one_of(CANDIDATES, CANDIDATES)
    episodes: int = bounded(400, 8, 100_000, doc="physics episodes logged")
    random_strategies: int = bounded(5, 0, 100, doc="beside the defaults")
    min_closure: float = bounded(0.2, 0.0, 1.0, doc="share of what remains")
    alpha: float = bounded(0.01, 0.0, 1.0, doc="family-wise level per round")
    bootstrap: int = bounded(200, 0, 100_000)
    k: int = bounded(5, 1, 100, doc="open-loop horizon")
    privileged: bool = documented(False, "the simulator's whole log; else what a deployment records")


def heldout_needed(candidates: int, alpha: float) -> int:
    """The fewest held-out episodes whose signed-rank p-value (2^-n at best) passes Holm's first step."""
    need = int(np.ceil(np.log2(max(candidates, 1) / alpha) + 1e-12))
    return need + (0.5**need * max(candidates, 1) >= alpha)  # at exactly alpha / candidates the test still fails


# Physics episodes logged to calibrate the model before learning (``anytime learn --model calibrate``). On
# normal.yaml, seeds 0-9, 20 and 30 episodes give the same verdict and the same fitted lags and limits as 100
# (10 are too few: nothing is selected), in about half the time (0.71 s against 1.34 s, median): 30 leaves a margin.
CALIBRATION_EPISODES = 30


@dataclass(frozen=True)
class ModelMonitorConfig:
    """The model monitor (condition ``anytime_model``): does the learner's model still agree with the
    executed physics episodes, and if not, which catalogue effects bring it back."""

    window: int = bounded(40, 4, 100_000, doc="executed episodes kept")
    check_every: int = bounded(10, 1, 100_000, doc="executed episodes between checks")
    min_episodes: int = bounded(24, 4, 100_000, doc="episodes after a change before fitting")
    calibrate_after: int = bounded(24, 0, 100_000, doc="initial calibration; 0: none")
    candidates: tuple[str, ...] = one_of(CANDIDATES, CANDIDATES)
    performance_window: int = bounded(30, 3, 100_000, doc="executed payoffs tested")
    performance_alpha: float = bounded(0.01, 0.0, 1.0)


@dataclass(frozen=True)
class CalibrationConfig:
    """``anytime learn --model calibrate``: refit the model on the learned strategy's own physics episodes at
    generations ``refit_first`` x ``refit_factor``^k. A model fitted to the default strategies' episodes is right
    where they go; a strategy learned on it goes where it is wrong, and gains there."""

    refit_first: int = bounded(100, 0, 10**9, doc="first refit's generation; 0: none")
    refit_factor: int = bounded(4, 2, 1000, doc="each refit this many times later")


@dataclass(frozen=True)
class MonitorConfig:
    window: int = bounded(50, 2, 100_000, doc="the paper: 50 samples")
    alpha: float = bounded(0.05, 0.0, 1.0)
    test_every: int = bounded(25, 1, 100_000, doc="samples between tests")
    detector: str = one_of("paper", ("paper", "glr"), doc="paper: t- and F-tests on a window")
    glr_threshold: float = bounded(18.0, 1.0, 1000.0, doc="log-likelihood ratio to alarm")
    speed: bool = True
    turn: bool = documented(False, "also monitor the target's turn distribution [RG94]")
    model: ModelMonitorConfig = ModelMonitorConfig()
    calibration: CalibrationConfig = CalibrationConfig()
    observation: ObservationConfig = ObservationConfig()
