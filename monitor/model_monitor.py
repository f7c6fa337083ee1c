"""The model monitor: does the learner's kinematic model still agree with what the execution
system saw in the physics world? If not, which catalogue effects bring it back, and when can no
model of the catalogue agree (a disagreement, the paper's future work)?

In the style of river's drift detectors: the constructor's arguments are kept as given, the state
is rebuilt in ``_reset()``, ``update(...)`` returns the monitor, and results are read-only
properties. Every ``check_every`` executed episodes it runs the remaining-gap test of the
diagnosis on its window of logged episodes; when that fails, it locates the change in the
per-episode gaps, waits for ``min_episodes`` episodes after it, and refits the catalogue from the
current model (forward selection warm-started there). A refit whose parameters stay inside their
intervals and whose effects are the same changes nothing. When no model of the catalogue agrees, the gap the
best one left is the reference: the monitor refits only when the gap grows materially beyond it.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque

import numpy as np
from scipy import stats

from ..agents.rules import Strategy
from ..agents.settings import DecisionSettings
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.residual_terms import Residual, from_coefficients
from .config import DiagnosisConfig, ModelMonitorConfig
from .diagnosis import check, diagnose
from .estimate import residuals
from .fitting import effect_summary, model_with
from .gap import episode_gaps, floor_residuals, gap
from .observation import ObservedLog
from .replay import EpisodeLog
from .verdict import ModelFit, Verdict


def change_point(excess: np.ndarray, min_side: int = 2) -> int:
    """The index from which the per-episode excess is highest on average (a mean-shift split), or 0
    when the later part is not worse than the earlier.

    >>> change_point(np.array([0.0, 0.1, 0.0, 0.1, 5.0, 5.2, 4.9]))
    4
    >>> change_point(np.ones(6))
    0
    """
    n = len(excess)
    best, where = 0.0, 0
    for k in range(min_side, n - min_side + 1):
        shift = excess[k:].mean() - excess[:k].mean()
        stat = shift * np.sqrt(k * (n - k) / n)
        if stat > best:
            best, where = stat, k
    return where


def _residual_moved(old: Residual, new: Residual, rel: float = 0.1) -> bool:
    """Other terms, or a coefficient more than ``rel`` of its size away.

    >>> _residual_moved(Residual(), Residual())
    False
    """
    a = np.append(old.weights(), old.range_reading)
    b = np.append(new.weights(), new.range_reading)
    if not np.array_equal(a != 0, b != 0) or old.lags() != new.lags():
        return True
    return bool(np.any(np.abs(a - b) > rel * np.maximum(np.abs(a), np.abs(b))))


class ModelMonitor:
    def __init__(
        self,
        config: ModelMonitorConfig,
        diagnosis: DiagnosisConfig,
        task: TaskParams,
        model: ModelParams,
        decision: DecisionSettings | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config
        self.diagnosis = diagnosis
        self.task = task
        self.initial_model = model
        self.decision = decision
        self.rng = rng
        self._reset()

    def _reset(self) -> None:
        self._model = self.initial_model
        self._window: deque[tuple[int, EpisodeLog | ObservedLog]] = deque(maxlen=self.config.window)
        self._since = 0
        self._changed: ModelParams | None = None
        self._disagreement: dict | None = None
        self._fits: list[dict] = []
        self._disagreements: list[dict] = []
        self._checks = 0
        self._calibrated = self.config.calibrate_after == 0
        self._disagreeing = False
        self._agrees: bool | None = None
        self._left: np.ndarray | None = None  # per-episode gaps the best model left when no model agreed
        self._seconds = 0.0
        self._cfg = dataclasses.replace(self.diagnosis, candidates=self.config.candidates, bootstrap=0)

    def update(self, episode: int, log: EpisodeLog | ObservedLog, strategies: list[Strategy], target: TargetSpeed,
               force: bool = False) -> ModelMonitor:  # fmt: skip
        """One executed episode (its log, strategy ids indexing ``strategies``); ``force`` checks now."""
        self._window.append((episode, log))
        self._since += 1
        self._changed, self._disagreement = None, None
        n = len(self._window)
        if not self._calibrated:
            if n >= self.config.calibrate_after:
                t0 = time.perf_counter()
                self._refit(list(self._window), episode, strategies, target, "calibration")
                self._calibrated = True
                self._seconds += time.perf_counter() - t0
            return self
        if force or (self._since >= self.config.check_every and n >= self.config.min_episodes):
            self._check(episode, strategies, target)
        return self

    def check_now(self, episode: int, strategies: list[Strategy], target: TargetSpeed) -> ModelMonitor:
        """Check at once (the performance trigger), whatever the schedule of checks."""
        self._changed, self._disagreement = None, None
        if self._calibrated and len(self._window) >= 4:
            self._check(episode, strategies, target)
        return self

    def _check(self, episode: int, strategies: list[Strategy], target: TargetSpeed) -> None:
        t0 = time.perf_counter()
        self._since = 0
        self._compare(episode, strategies, target)
        self._seconds += time.perf_counter() - t0

    def _compare(self, episode: int, strategies: list[Strategy], target: TargetSpeed) -> None:
        self._checks += 1
        logs = [lg for _, lg in self._window]
        both = type(logs[0]).concat(logs)
        idx = np.arange(both.n)
        fit, ho = both.subset(idx[idx % 2 == 0]), both.subset(idx[idx % 2 == 1])
        if self._disagreeing and self._left is not None and not self._moved_gap(both):
            self._agrees = False  # the disagreement the last fit left, no larger or smaller: the world has not changed
            return
        r = check(fit, ho, self._model, strategies, self.task, target, self._cfg, self.decision, self.rng)
        if not r["remaining_gap"].significant:
            self._agrees, self._disagreeing = True, False
            return
        self._agrees = False
        floor = episode_gaps(floor_residuals(both, strategies, self.task, target, self._model, self.decision, self.rng))
        if isinstance(both, ObservedLog):  # the floor's episodes are fresh ones: only their level compares
            floor = np.full_like(floor, floor.mean())
        excess = episode_gaps(residuals(both, self._model)) - floor
        start = change_point(excess)
        if start > 0:
            start = min(start + 1, len(excess))  # a margin: the split can land one episode early
        recent = list(self._window)[start:]
        if len(recent) < self.config.min_episodes:  # too few episodes since the change: look again soon
            self._since = self.config.check_every - (self.config.min_episodes - len(recent))
            return
        self._refit(recent, episode, strategies, target, "check")

    def _refit(self, entries: list[tuple[int, EpisodeLog]], episode: int, strategies: list[Strategy], target: TargetSpeed,
               reason: str) -> None:  # fmt: skip
        both = type(entries[0][1]).concat([lg for _, lg in entries])
        idx = np.arange(both.n)
        fit, ho = both.subset(idx[idx % 2 == 0]), both.subset(idx[idx % 2 == 1])
        r = diagnose(fit, ho, strategies, self.task, target, self._model, self._cfg, self.rng or np.random.default_rng(0),
                     self.decision)  # fmt: skip
        v = r["verdict"]
        new = model_with(self._model, {k: np.array(x) for k, x in v.model_params.items()})
        explained = not v.remaining_gap.significant
        found = {} if explained else v.residual  # no catalogue model agrees: what was discovered, as a residual
        new = dataclasses.replace(new, residual=from_coefficients(found))
        moved = self._moved(v) or _residual_moved(self._model.residual, new.residual)
        if explained:
            self._disagreeing = False
            self._agrees = True
        else:
            if not self._disagreeing:
                d = {"episode": episode, "one_step_rms": v.remaining_gap.one_step_rms,
                     "floor": v.remaining_gap.floor, "best_effects": sorted(v.model_params),
                     "discovered": [{k: x[k] for k in ("variable", "formula", "heldout_closure", "support")}
                                    for x in v.discovered[:3]]}  # fmt: skip
                self._disagreement = d
                self._disagreements.append(d)
            self._disagreeing = True
        closure = v.closure
        if found:  # the model it would adopt is the catalogue's and the residual: what it closes of the gap its model
            # leaves now (the diagnosis's own closure is of the catalogue alone, from a model without its residual)
            now = gap(residuals(ho, self._model))
            closure = 1.0 - gap(residuals(ho, new)) / now if now > 0 else 0.0
        restart = moved and (explained or closure >= self._cfg.min_closure)
        if restart:  # the best model it has
            self._model = new
            self._changed = new
            first = entries[0][0]
            while self._window and self._window[0][0] < first:  # older episodes belong to the old world
                self._window.popleft()
        self._left = None if explained else episode_gaps(residuals(both, self._model))
        self._fits.append(ModelFit(episode, reason, [entries[0][0], entries[-1][0]], sorted(v.model_params), v.model_params,
                                   v.model_intervals, "catalogue and residual" if found else "catalogue", found, explained,
                                   v.remaining_gap.one_step_rms, v.remaining_gap.floor, restart, closure))  # fmt: skip

    def _moved_gap(self, log: EpisodeLog) -> bool:
        """Has the model's gap on ``log`` moved materially and significantly from what it left at its last fit, up
        (the world changed again) or down (the world came back to the model)? With no model of the catalogue in
        agreement, that, not the floor, tells a changed world from the same one."""
        now = episode_gaps(residuals(log, self._model))
        left = self._left
        ratio = now.mean() / max(left.mean(), 1e-300)
        if 1.0 - self._cfg.min_closure <= ratio <= 1.0 + self._cfg.min_closure:
            return False
        return bool(stats.ttest_ind(now, left, equal_var=False).pvalue < self._cfg.alpha)

    def _moved(self, v: Verdict) -> bool:
        """Did the refit change the model: other effects, or a parameter outside its new interval?"""
        old = effect_summary(self._model)
        if set(old) != set(v.model_params):
            return True
        for nm, val in old.items():
            iv = v.model_intervals.get(nm)
            if iv is None:
                if not np.allclose(val, v.model_params[nm]):
                    return True
                continue
            lo, hi = np.array(iv).T
            if np.any(np.array(val) < lo - 1e-9) or np.any(np.array(val) > hi + 1e-9):
                return True
        return False

    @property
    def model(self) -> ModelParams:
        """The best model the monitor has."""
        return self._model

    @property
    def changed(self) -> ModelParams | None:
        """The new model if the last update changed it (send it with a restart notice), else None."""
        return self._changed

    @property
    def disagreement(self) -> dict | None:
        """The disagreement the last update found: no catalogue model agrees with the world."""
        return self._disagreement

    @property
    def agrees(self) -> bool | None:
        """Whether the last check found the model in agreement (None before the first)."""
        return self._agrees

    @property
    def fits(self) -> list[ModelFit]:
        return list(self._fits)

    @property
    def disagreements(self) -> list[dict]:
        return list(self._disagreements)

    @property
    def checks(self) -> int:
        return self._checks

    @property
    def seconds(self) -> float:
        """Wall time spent in checks and fits."""
        return self._seconds

    @property
    def n(self) -> int:
        return len(self._window)
