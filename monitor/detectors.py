"""Sequential change detectors for the target's speed, in the style of river's drift detectors.

:class:`GLRGaussian` is a generalised likelihood-ratio test for a joint change in the mean and the
variance of a Gaussian whose pre-change law is known (the learner's current model). After each
sample it maximises, over the change points of the last ``horizon`` samples, the log-likelihood
ratio of "N(mean, sd) until k, then the samples' own Gaussian" against "N(mean, sd) throughout",
and alarms when that maximum exceeds ``threshold``. Detection and estimation are separate: after an
alarm it collects samples from the estimated change point on until the new mean is known to
``precision`` of the new standard deviation (one standard error), and only then reports the change,
once, with clean parameters.

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> d = GLRGaussian(mean=250.0, sd=33.3)
>>> for x in rng.normal(250.0, 33.3, 600):
...     _ = d.update(x)
>>> d.changes
0
>>> for x in rng.normal(400.0, 10.0, 200):
...     _ = d.update(x)
>>> d.changes, round(d.mean), round(d.sd)
(1, 400, 10)
"""

from __future__ import annotations

from collections import deque
from typing import Protocol, Self, runtime_checkable

import numpy as np

NAN = float("nan")


@runtime_checkable
class Detector(Protocol):
    """What the paper's monitor asks of a change detector on one stream of samples (the target's speeds or
    turns): every detector takes one sample per ``update`` and returns itself, keeps its constructor's
    arguments as attributes and rebuilds its state from them in ``_reset``, and says after each update
    whether it reported a change, with the law it now holds. Evidence it does not have reads as nan."""

    initial_mean: float
    initial_sd: float

    def update(self, x: float) -> Self: ...

    def _reset(self) -> None: ...

    @property
    def change_detected(self) -> bool:
        """The last update reported a change: the model's law is now :attr:`mean`, :attr:`sd`."""
        ...

    @property
    def refined(self) -> bool:
        """The last update refined the law inside an epoch: an update of the model, not a restart."""
        ...

    @property
    def changes(self) -> int: ...

    @property
    def mean(self) -> float: ...

    @property
    def sd(self) -> float: ...

    @property
    def statistic(self) -> float:
        """A sequential test's last statistic (nan for a windowed test)."""
        ...

    @property
    def p_mean(self) -> float:
        """A windowed test's last p-value on the mean (nan for a sequential one)."""
        ...

    @property
    def p_var(self) -> float: ...


class LawDetector:
    """What every speed detector holds, read-only: the law it now takes the samples to follow, and the changes it
    reported. A detector sets ``_mean``, ``_sd``, ``_detected`` and ``_changes``; these properties are the only way
    out."""

    _mean: float
    _sd: float
    _detected: bool
    _changes: int

    @property
    def change_detected(self) -> bool:
        """Whether the last update reported a change: the law is now :attr:`mean`, :attr:`sd` (once per change)."""
        return self._detected

    @property
    def changes(self) -> int:
        return self._changes

    @property
    def mean(self) -> float:
        """The model's mean: the law it was given, until it reports a change."""
        return self._mean

    @property
    def sd(self) -> float:
        return self._sd


class GLRGaussian(LawDetector):
    def __init__(
        self,
        mean: float,
        sd: float,
        threshold: float = 18.0,
        horizon: int = 200,
        min_samples: int = 5,
        precision: float = 0.15,
        min_estimate: int = 30,
        sd_floor: float = 1.0,
        refine: int = 200,
    ) -> None:
        self.initial_mean = mean
        self.initial_sd = sd
        self.threshold = threshold
        self.horizon = horizon
        self.min_samples = min_samples
        self.precision = precision
        self.min_estimate = min_estimate
        self.sd_floor = sd_floor
        self.refine = refine
        self._reset()

    def _reset(self) -> None:
        self._mean = float(self.initial_mean)
        self._sd = max(float(self.initial_sd), self.sd_floor)
        self._recent: deque[float] = deque(maxlen=self.horizon)
        self._estimating: list[float] | None = None
        self._stat = 0.0
        self._detected = False
        self._alarm = False
        self._changes = 0
        self._alarms = 0
        self._n = 0
        self._epoch: list[float] | None = None  # samples since the last reported change, while refining
        self._refined = False

    def update(self, x: float) -> GLRGaussian:
        x = float(x)
        self._n += 1
        self._detected = self._alarm = self._refined = False
        self._recent.append(x)
        if self._epoch is not None and self._estimating is None:  # refine the new law from its own samples
            self._epoch.append(x)
            e = np.asarray(self._epoch)
            mean, sd = float(e.mean()), max(float(e.std(ddof=1)), self.sd_floor)
            if abs(mean - self._mean) > sd / np.sqrt(len(e)) or abs(sd - self._sd) > sd / np.sqrt(2 * len(e)):
                self._mean, self._sd, self._refined = mean, sd, True
            if len(e) >= self.refine:
                self._epoch = None
        if self._estimating is not None:  # after an alarm: wait for a clean estimate
            self._estimating.append(x)
            self._try_report()
            return self
        r = np.asarray(self._recent)
        if len(r) < self.min_samples:
            return self
        k, self._stat = self._split(r, self.min_samples)
        if self._stat > self.threshold:
            self._alarm = True
            self._alarms += 1
            self._estimating = list(r)  # everything in view; the change point is refined before reporting
        return self

    def _split(self, r: np.ndarray, min_after: int) -> tuple[int, float]:
        """The change point k maximising the log-likelihood ratio of r[k:] under its own Gaussian
        against the model's, and that maximum (suffix sums: one pass)."""
        n = len(r)
        z = (r - self._mean) / self._sd
        m = np.arange(n, 0, -1, dtype=float)
        s1 = np.cumsum(r[::-1])[::-1]
        s2 = np.cumsum((r**2)[::-1])[::-1]
        q = np.cumsum((z**2)[::-1])[::-1]
        mu = s1 / m
        var = np.maximum(s2 / m - mu**2, (self.sd_floor**2) / 4)
        llr = 0.5 * m * np.log(self._sd**2 / var) - 0.5 * m + 0.5 * q
        llr[m < min_after] = -np.inf
        k = int(np.argmax(llr))
        return k, float(llr[k])

    def _try_report(self) -> None:
        buf = np.asarray(self._estimating)
        k, _ = self._split(buf, self.min_samples)
        post = buf[k:]
        m = len(post)
        if m < self.min_estimate:
            return
        mean, sd = float(post.mean()), float(post.std(ddof=1))
        if 1.0 / np.sqrt(m) > self.precision:  # the mean known to within `precision` of the sd (one standard error)
            return
        self._mean, self._sd = mean, max(sd, self.sd_floor)
        self._estimating = None
        self._recent.clear()
        self._epoch = list(post) if self.refine > len(post) else None
        self._detected = True
        self._changes += 1

    @property
    def alarm(self) -> bool:
        """Whether the last update raised the alarm (estimation starts; no report yet)."""
        return self._alarm

    @property
    def refined(self) -> bool:
        """Whether the last update refined the new law's parameters (an update, not a restart)."""
        return self._refined

    @property
    def estimating(self) -> bool:
        return self._estimating is not None

    @property
    def alarms(self) -> int:
        return self._alarms

    @property
    def statistic(self) -> float:
        """The last maximal log-likelihood ratio."""
        return self._stat

    @property
    def p_mean(self) -> float:
        """A sequential test has no window's p-value."""
        return NAN

    @property
    def p_var(self) -> float:
        return NAN

    @property
    def n(self) -> int:
        return self._n
