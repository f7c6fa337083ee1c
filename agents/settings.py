"""The decision maker's settings (``learning:`` in a scenario), apart from its compiled kernels: light, no numba."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DecisionSettings:
    """How conflicts between matching rules are resolved; the learner's settings (``learning:``)."""

    sd_weight: float = 0.1  # strength = mean - sd_weight * sd
    strength_conflict: bool = True  # False: the rule listed first wins
    bid_bias: float = np.inf  # inf: the strongest rule wins; finite: actions bid strength ** bias
