"""The monitor: golden values on a seeded stream, the river-style API, and the sampling of the world."""

import numpy as np
import pytest

from anytime_learning.monitor.drift import GaussianMonitor


def stream(seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.normal(250.0, 33.3, 100), rng.normal(450.0, 10.0, 100)])


def test_golden_values_on_a_seeded_stream() -> None:
    m = GaussianMonitor(mean=250.0, sd=33.3, window=50, alpha=0.05, test_every=25)
    changes = []
    for i, x in enumerate(stream()):
        assert m.update(x) is m
        if m.change_detected:
            changes.append((i, round(m.mean, 3), round(m.sd, 3)))
    assert changes == GOLDEN
    assert m.tests == 4 and m.changes == 3


# computed once from the stream above; any change to the tests' arithmetic shows here
GOLDEN = [(49, 240.255, 29.771), (124, 347.92, 103.582), (174, 447.921, 9.094)]


def test_p_values_match_scipy_for_known_parameters() -> None:
    from scipy import stats

    x = np.random.default_rng(3).normal(260.0, 30.0, 50)
    m = GaussianMonitor(mean=250.0, sd=33.3, window=50, alpha=1e-9, test_every=50)
    for v in x:
        m.update(v)
    assert m.p_mean == pytest.approx(stats.ttest_1samp(x, 250.0).pvalue)
    f = x.var(ddof=1) / 33.3**2
    want = 2 * min(stats.chi2.cdf(f * 49, 49), stats.chi2.sf(f * 49, 49))
    assert m.p_var == pytest.approx(want, rel=1e-4)
    assert not m.change_detected and m.mean == 250.0


def test_no_test_before_the_window_fills_and_results_are_read_only() -> None:
    m = GaussianMonitor(mean=0.0, sd=1.0, window=10)
    for _ in range(9):
        m.update(100.0)
    assert np.isnan(m.p_mean) and m.changes == 0
    with pytest.raises(AttributeError):
        m.mean = 3.0  # type: ignore[misc]


def test_stationary_false_alarm_rate_is_near_the_level() -> None:
    rng = np.random.default_rng(11)
    alarms = tests = 0
    for _ in range(40):
        m = GaussianMonitor(mean=250.0, sd=33.3, window=50, alpha=0.05, test_every=50)
        for x in rng.normal(250.0, 33.3, 1000):
            m.update(x)
        alarms += m.changes
        tests += m.tests
    rate = alarms / tests  # two tests at 5% each: about 1 - 0.95^2 = 0.0975
    assert 0.05 < rate < 0.15, rate


def observed(normal, mean: float, sd: float, seed: int, episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Speed and turn samples a still tracker sees in the physics world (no detection)."""
    from anytime_learning.experiments.runtime.build import make_world
    from anytime_learning.monitor.observe import target_samples
    from anytime_learning.world.params import TargetSpeed
    from anytime_learning.world.rollout import rollout
    from anytime_learning.world.task import draw_noise
    from tests.conftest import Constant, replace

    task = replace(normal.world.task, detection_p0=0.0)
    noise = draw_noise(np.random.default_rng(seed), episodes, task.steps)
    out = rollout(make_world(normal, "physics"), Constant(speed=0.0), task, TargetSpeed(mean, sd), noise, trace=True)
    a = out.trace.arrays()
    samples = [target_samples(a, e) for e in range(episodes)]
    return np.concatenate([x[0] for x in samples]), np.concatenate([x[1] for x in samples])


def test_samples_come_from_course_changes_before_detection(normal) -> None:
    speeds, _ = observed(normal, 400.0, 10.0, seed=0, episodes=40)
    assert len(speeds) > 100
    assert abs(speeds.mean() - 400.0) < 10.0 and 5.0 < speeds.std() < 25.0


def test_turn_samples_follow_the_random_walk(normal) -> None:
    _, turns = observed(normal, 250.0, 33.3, seed=1, episodes=60)
    # new headings are the old +- U(0, 90) deg: mean 0, sd 90 / sqrt(3) = 52 deg
    assert len(turns) > 150 and abs(turns.mean()) < 8.0 and 42.0 < turns.std() < 60.0
    m = GaussianMonitor(mean=0.0, sd=90.0 / np.sqrt(3.0), window=50, alpha=0.01, test_every=25)
    for x in turns:
        m.update(x)
    assert m.tests == (len(turns) - 50) // 25 + 1 and m.changes == 0  # the true law: no alarm
