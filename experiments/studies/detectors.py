"""``anytime bench --monitor``: the speed monitor's detectors against river's on the same streams.

A stream is the Table 1 schedule as the execution system sees it: about 6 speed samples per executed
episode, each with 3% sensor noise, the target's speed clipped at 0. "Settled" samples lie more than
300 samples after a change. Detection delay counts samples from the change to the first alarm;
a change with no alarm before the next is missed; restarts are the detector's reports of a change
(for the project's detectors, the restart notices the learner would get).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...monitor.detectors import GLRGaussian
from ...monitor.drift import GaussianMonitor
from ..config.scenario import Scenario, load

SETTLED = 300


def stream(scenario: Scenario, rng: np.random.Generator, per_episode: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    """(samples, the index of each change)."""
    xs, changes = [], []
    for k, seg in enumerate(scenario.anytime.schedule):
        n = rng.poisson(per_episode * (seg.last - seg.first + 1))
        if k:
            changes.append(sum(len(x) for x in xs))
        x = np.maximum(rng.normal(seg.mean, seg.sd, n), 0.0)
        xs.append(x * (1.0 + 0.03 * rng.standard_normal(n)))
    return np.concatenate(xs), np.array(changes)


def _project(kind: str, mean: float, sd: float) -> Callable[[float], tuple[bool, bool]]:
    """(alarm, restart) after each sample."""
    if kind == "paper":
        m = GaussianMonitor(mean, sd, window=50, alpha=0.01, test_every=25)

        def step(x: float) -> tuple[bool, bool]:
            d = m.update(x).change_detected
            return d, d
    else:
        g = GLRGaussian(mean, sd)

        def step(x: float) -> tuple[bool, bool]:
            g.update(x)
            return g.alarm, g.change_detected

    return step


def _river(kind: str) -> Callable[[float], tuple[bool, bool]]:
    from river import drift  # imported here: river is a bench extra ([bench])

    det = {"ADWIN": drift.ADWIN, "PageHinkley": lambda: drift.PageHinkley(mode="both"), "KSWIN": drift.KSWIN}[kind]()

    def step(x: float) -> tuple[bool, bool]:
        det.update(x)
        return det.drift_detected, det.drift_detected

    return step


def score(events: np.ndarray, changes: np.ndarray, n: int) -> dict:
    """Delays, misses, false alarms per 1000 settled samples and restarts per change for one stream."""
    bounds = np.append(changes, n)
    delays, missed, per_change = [], 0, []
    for c, nxt in zip(changes, bounds[1:], strict=True):
        hit = events[(events >= c) & (events < nxt)]
        per_change.append(len(hit))
        if len(hit):
            delays.append(int(hit[0] - c))
        else:
            missed += 1
    starts = np.concatenate([[0], changes])
    settled = sum(max(0, e - (s + SETTLED if s else 0)) for s, e in zip(starts, bounds, strict=True))
    false = sum(int(((events >= (s + SETTLED if s else 0)) & (events < e)).sum()) for s, e in zip(starts, bounds, strict=True))
    return {"delays": delays, "missed": missed, "false": false, "settled": settled, "per_change": per_change}


def detector_benchmark(streams: int = 20, seed: int = 0) -> dict:
    scenario = load("table1")
    first = scenario.anytime.schedule[0]
    kinds = {"paper": lambda: _project("paper", first.mean, first.sd), "glr": lambda: _project("glr", first.mean, first.sd)}
    try:
        import river  # noqa: F401  (optional: compare only when installed)

        kinds |= {k: (lambda k=k: _river(k)) for k in ("ADWIN", "PageHinkley", "KSWIN")}
    except ImportError:
        pass
    rows = {}
    rng = np.random.default_rng(seed)
    data = [stream(scenario, rng) for _ in range(streams)]
    for name, make in kinds.items():
        alarms_all, restarts_all = [], []
        for x, changes in data:
            step = make()
            marks = np.array([step(v) for v in x], bool).reshape(-1, 2)
            alarms_all.append(score(np.nonzero(marks[:, 0])[0], changes, len(x)))
            restarts_all.append(score(np.nonzero(marks[:, 1])[0], changes, len(x)))
        delays = [d for s in alarms_all for d in s["delays"]]
        per_change = [c for s in restarts_all for c in s["per_change"]]
        rows[name] = {
            "median_delay": float(np.median(delays)) if delays else None,
            "p90_delay": float(np.percentile(delays, 90)) if delays else None,
            "missed": f"{sum(s['missed'] for s in alarms_all)}/{sum(len(c) for _, c in data)}",
            "false_per_1000_settled": 1000.0 * sum(s["false"] for s in alarms_all) / max(sum(s["settled"] for s in alarms_all), 1),
            "restarts_per_change": float(np.mean(per_change)),
            "one_restart_share": float(np.mean([c == 1 for c in per_change])),
        }
    return {"streams": streams, "samples_per_stream": float(np.mean([len(x) for x, _ in data])), "detectors": rows}
