"""What a diagnosis concludes, as typed records: the layers above (the model monitor, the calibration, the commands,
the API) read these fields, and they become a dictionary only where they are written to a file
(``experiments.runtime.files.strict``). The field names are ``diagnosis.json``'s keys.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.params import ModelParams


@dataclass(frozen=True)
class Power:
    """Can the tests decide at all (``monitor.diagnosis.decidability``)?"""

    decidable: bool
    heldout_episodes: int
    heldout_needed: int
    episodes_needed: int
    smallest_p: float
    candidates: int
    alpha: float


@dataclass(frozen=True)
class RemainingGap:
    """The gap the chosen model leaves on held-out episodes: above the floor, and predictable from the state?"""

    one_step_rms: float
    floor: float
    p_value: float
    excess_share: float
    excess_p_value: float
    predictable_share: float
    predictable_p_value: float
    unpredictable_rms: float
    significant: bool


@dataclass(frozen=True)
class Verdict:
    """The catalogue's effects chosen, with their values and intervals (``params``: the chosen effects';
    ``model_params``: every effect of the fitted model), whether the gap is explained, how far it closes, what was
    discovered beyond the catalogue and how far that closes as the model's residual."""

    effects: list[str]
    params: dict[str, list[float]]
    model_params: dict[str, list[float]]
    intervals: dict[str, list]
    model_intervals: dict[str, list]
    unidentifiable: list[str]
    dropped: list[str]
    decidable: bool
    power: Power
    explained: bool
    significant_gap: bool
    remaining_gap: RemainingGap
    inseparable: list[list[str]]
    discovered: list[dict]
    closure: float
    one_step_rms_before: float
    one_step_rms_after: float
    kstep_before: float
    kstep_after: float
    kstep_closure: float
    task_gap_before: float
    task_gap_after: float
    rank_correlation_before: float
    rank_correlation_after: float
    residual: dict[str, dict[str, float]]
    one_step_rms_residual: float
    residual_closure: float
    task_gap_residual: float


@dataclass(frozen=True)
class ModelFit:
    """One of the model monitor's fits: when and why it fitted, on which executed episodes, the model it found
    (the catalogue's effects, with the discovered residual where no catalogue model agrees), how far that closes
    the gap its model left, and whether it took the model and restarted learning."""

    episode: int
    reason: str  # calibration, check, performance
    episodes_used: list[int]  # the first and the last executed episode of its window
    effects: list[str]
    params: dict[str, list[float]]
    intervals: dict[str, list]
    kind: str  # "catalogue", or "catalogue and residual"
    residual: dict[str, dict[str, float]]
    explained: bool
    one_step_rms: float
    floor: float
    restart: bool
    closure: float


@dataclass(frozen=True)
class Selection:
    """The forward selection's outcome (``monitor.diagnosis.select``): the final model, the effects it chose and
    the ones of the given model it dropped, their values and intervals and those no episode pins down, its
    held-out gap and residuals, and the record of every round (``rounds``; ``first``, the first round's
    candidates; ``inseparable``, pairs the episodes cannot tell apart)."""

    final: ModelParams
    chosen: list[str]
    dropped: list[str]
    values: dict[str, np.ndarray]
    gap: float
    res: np.ndarray
    rounds: list[dict]
    first: list[dict]
    inseparable: list[dict]
    intervals: dict[str, np.ndarray]
    unidentifiable: list[str]
