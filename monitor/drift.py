"""Change detection on a Gaussian parameter of the world, in the style of river's drift detectors.

The monitor keeps the ``window`` most recent observed samples and tests them against the model's
current parameters, every ``test_every`` samples once the window is full: a two-sided t-test
on the mean and a two-sided F-test on the variance. The initial parameters count as known (a
one-sample t-test; F with infinite denominator degrees of freedom); parameters the monitor has
fitted are estimates from a window of samples, so later tests compare two samples (Welch's t,
F with the window's degrees of freedom). When either test rejects at level ``alpha``,
the monitor adopts the window's mean and sd as the model's parameters, raises ``change_detected``
for that update and starts a fresh window, so the next test sees only samples after the change.

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> m = GaussianMonitor(mean=250.0, sd=33.3)
>>> for x in rng.normal(250.0, 33.3, 200):
...     _ = m.update(x)
>>> m.changes
0
>>> for x in rng.normal(400.0, 10.0, 120):
...     _ = m.update(x)
>>> m.changes, round(m.mean), round(m.sd)
(2, 399, 12)
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy import stats

from .detectors import LawDetector


class GaussianMonitor(LawDetector):
    def __init__(
        self,
        mean: float,
        sd: float,
        window: int = 50,
        alpha: float = 0.05,
        test_every: int = 25,
    ) -> None:
        self.initial_mean = mean
        self.initial_sd = sd
        self.window = window
        self.alpha = alpha
        self.test_every = test_every
        self._reset()

    def _reset(self) -> None:
        self._samples: deque[float] = deque(maxlen=self.window)
        self._mean = float(self.initial_mean)
        self._sd = float(self.initial_sd)
        self._p_mean = float("nan")
        self._p_var = float("nan")
        self._t = float("nan")
        self._f = float("nan")
        self._detected = False
        self._changes = 0
        self._since = 0
        self._tests = 0
        self._model_n: int | None = None  # None: the parameters are known, not estimated

    def update(self, x: float) -> GaussianMonitor:
        self._samples.append(float(x))
        self._since += 1
        self._detected = False
        if len(self._samples) < self.window or self._since < self.test_every:
            return self
        self._since = 0
        self._tests += 1
        s = np.asarray(self._samples)
        n = len(s)
        obs_mean, obs_var = float(s.mean()), float(s.var(ddof=1))
        m_n = self._model_n
        model_var = self._sd**2
        se2 = obs_var / n + (model_var / m_n if m_n else 0.0)
        if m_n:  # Welch-Satterthwaite degrees of freedom
            df = se2**2 / ((obs_var / n) ** 2 / (n - 1) + (model_var / m_n) ** 2 / (m_n - 1)) if se2 > 0 else n - 1
        else:
            df = n - 1
        if se2 > 0:
            self._t = (obs_mean - self._mean) / np.sqrt(se2)
            self._p_mean = float(2.0 * stats.t.sf(abs(self._t), df))
        else:
            self._t, self._p_mean = 0.0, 1.0 if obs_mean == self._mean else 0.0
        if model_var > 0:
            self._f = obs_var / model_var
            if m_n:
                lo, hi = stats.f.cdf(self._f, n - 1, m_n - 1), stats.f.sf(self._f, n - 1, m_n - 1)
            else:  # known variance: F(n-1, inf), i.e. chi-square
                lo, hi = stats.chi2.cdf(self._f * (n - 1), n - 1), stats.chi2.sf(self._f * (n - 1), n - 1)
            self._p_var = float(min(1.0, 2.0 * min(lo, hi)))
        else:
            self._f, self._p_var = float("inf"), 0.0 if obs_var > 0 else 1.0
        if self._p_mean < self.alpha or self._p_var < self.alpha:
            self._mean, self._sd = obs_mean, float(np.sqrt(obs_var))
            self._model_n = n
            self._detected = True
            self._changes += 1
            self._samples.clear()
        return self

    @property
    def refined(self) -> bool:
        """A windowed test changes the law only with a change."""
        return False

    @property
    def statistic(self) -> float:
        """A windowed test has no sequential statistic: its evidence is :attr:`p_mean` and :attr:`p_var`."""
        return float("nan")

    @property
    def p_mean(self) -> float:
        """p-value of the last t-test (nan until the window is full)."""
        return self._p_mean

    @property
    def p_var(self) -> float:
        return self._p_var

    @property
    def t_statistic(self) -> float:
        return self._t

    @property
    def f_statistic(self) -> float:
        return self._f

    @property
    def tests(self) -> int:
        """How many times the tests have run."""
        return self._tests

    @property
    def n(self) -> int:
        return len(self._samples)

    @property
    def samples(self) -> np.ndarray:
        return np.asarray(self._samples)
