"""The sequential speed detector: detection, estimation and refinement kept apart, on synthetic streams."""

import numpy as np
import pytest

from anytime_learning.experiments.studies.detectors import detector_benchmark, score
from anytime_learning.monitor.detectors import GLRGaussian


def test_one_report_per_change_with_clean_parameters() -> None:
    rng = np.random.default_rng(3)
    d = GLRGaussian(mean=250.0, sd=33.3)
    xs = np.concatenate([rng.normal(250, 33.3, 400), rng.normal(450, 10, 300), rng.normal(50, 16.6, 300)])
    reports, alarms = [], []
    for i, x in enumerate(xs):
        d.update(x)
        if d.alarm:
            alarms.append(i)
        if d.change_detected:
            reports.append((i, d.mean, d.sd))
    assert len(reports) == 2 and len(alarms) == 2
    assert 400 <= alarms[0] <= 410 and 700 <= alarms[1] <= 710  # detection within a few samples
    (i1, m1, s1), (i2, m2, s2) = reports
    assert i1 - alarms[0] >= 30 and abs(m1 - 450) < 5 and abs(s1 - 10) < 4  # estimated after the alarm, from after the change
    assert abs(m2 - 50) < 6 and abs(s2 - 16.6) < 6


def test_a_stationary_stream_raises_no_alarm_and_results_are_read_only() -> None:
    d = GLRGaussian(mean=400.0, sd=10.0)
    for x in np.random.default_rng(4).normal(400.0, 10.0, 5000):
        assert d.update(x) is d
    assert d.alarms == 0 and d.changes == 0 and d.n == 5000
    with pytest.raises(AttributeError):
        d.mean = 1.0  # type: ignore[misc]


def test_refinements_move_the_law_without_a_change() -> None:
    rng = np.random.default_rng(5)
    d = GLRGaussian(mean=250.0, sd=33.3)
    refined = 0
    for x in np.concatenate([rng.normal(250, 33.3, 300), rng.normal(400, 10, 300)]):
        d.update(x)
        refined += d.refined
    assert d.changes == 1 and refined >= 1 and abs(d.mean - 400) < 2 and abs(d.sd - 10) < 2


def test_score_counts_delays_misses_and_false_alarms() -> None:
    s = score(np.array([5, 420, 1100, 1150]), np.array([400, 1000]), 2000)
    assert s["delays"] == [20, 100] and s["missed"] == 0 and s["per_change"] == [1, 2]
    assert s["false"] == 1  # at 5: before any change, in a settled stretch ([0, 400))


def test_the_benchmark_reports_every_detector() -> None:
    pytest.importorskip("river")
    res = detector_benchmark(streams=2, seed=1)
    rows = res["detectors"]
    assert {"paper", "glr", "ADWIN", "PageHinkley", "KSWIN"} <= set(rows)
    assert rows["glr"]["missed"] == "0/8" and rows["glr"]["restarts_per_change"] == 1.0
    assert rows["glr"]["median_delay"] <= rows["ADWIN"]["median_delay"]


# Generic checks over every detector the paper's monitor can use, in the manner of river's estimator checks.
from anytime_learning.monitor.config import MonitorConfig  # noqa: E402
from anytime_learning.monitor.detectors import Detector  # noqa: E402
from anytime_learning.monitor.speed import DETECTORS  # noqa: E402


def _stream(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.normal(250.0, 33.3, 300), rng.normal(450.0, 10.0, 300)])


def _trajectory(d: Detector, xs: np.ndarray) -> list[tuple]:
    out = []
    for x in xs:
        assert d.update(x) is d
        out.append((d.change_detected, d.refined, d.changes, d.mean, d.sd, d.statistic, d.p_mean, d.p_var))
    return out


def test_the_registry_is_the_configs_choice() -> None:
    import dataclasses

    (f,) = [f for f in dataclasses.fields(MonitorConfig) if f.name == "detector"]
    assert set(DETECTORS) == set(f.metadata["choices"])


@pytest.mark.parametrize("name", sorted(DETECTORS))
def test_every_detector_keeps_the_contract(name: str) -> None:
    make = lambda: DETECTORS[name](MonitorConfig(), 250.0, 33.3)
    d = make()
    assert isinstance(d, Detector)
    assert (d.initial_mean, d.initial_sd) == (250.0, 33.3)  # the constructor's arguments, verbatim
    xs = _stream(11)
    first = _trajectory(d, xs)
    same = lambda a, b: np.array_equal(np.array(a, dtype=float), np.array(b, dtype=float), equal_nan=True)
    assert same(first, _trajectory(make(), xs))  # the same stream, the same answers
    d._reset()
    assert same(first, _trajectory(d, xs))  # _reset rebuilds the whole state from the stored arguments
    reports = [i for i, r in enumerate(first) if r[0]]
    assert len(reports) == first[-1][2] >= 1  # a change is reported on as many updates as it counts
    assert 300 <= reports[0] < 400, reports  # the shift at sample 300, found within 100 samples
    assert abs(first[-1][3] - 450.0) < 10.0 and first[-1][4] < 20.0  # and the law it holds is the new one
    evidence = np.array([r[5:] for r in first[50:]], dtype=float)
    assert np.isfinite(evidence).any(axis=1).all() or name == "paper"  # a sequential test always has its statistic
    assert np.isfinite(evidence[:, 1:]).any() or name == "glr"  # a windowed test has p-values
    for prop in ("change_detected", "changes", "mean", "sd", "statistic", "p_mean", "refined"):
        with pytest.raises(AttributeError):
            setattr(d, prop, 0)
