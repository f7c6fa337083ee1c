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
