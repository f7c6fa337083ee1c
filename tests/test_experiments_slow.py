"""The learner's experiment checks (issue "SAMUEL"): over 5 seeds, so marked slow (about 2 minutes).

Run with ``python3 -m pytest -m slow``.
"""

import pytest

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies import learning as ls

pytestmark = pytest.mark.slow


def test_normal_case_reaches_075_within_100_generations_and_beats_the_defaults() -> None:
    res = ls.curve_study(load("normal"), seeds=5, generations=[100], workers=2)
    mean = res["model_score"]["100"]["mean"]
    defaults = sum(res["defaults_model"].values()) / len(res["defaults_model"])
    assert mean >= 0.75, res["model_score"]
    assert mean >= defaults + 0.2, (mean, defaults)


@pytest.fixture(scope="module")
def specialisation() -> dict:
    return ls.specialisation_study(load("normal"), seeds=5, generations=100, workers=2)["played_in"]


def test_a_strategy_learned_fast_beats_the_normal_one_in_the_fast_case(specialisation) -> None:
    fast = specialisation["fast"]
    assert fast["fast"]["mean"] >= fast["normal"]["mean"] + 0.1, fast


@pytest.mark.xfail(
    strict=True,
    reason="not yet on the boat: in the slow case the slow-trained strategy scores 0.906 against "
    "0.916 for the normal one (5 seeds, 100 generations); the recalibration is open (issue 22)",
)
def test_the_slow_case_rewards_its_own_strategy(specialisation) -> None:
    slow = specialisation["slow"]
    assert slow["slow"]["mean"] > max(slow["normal"]["mean"], slow["fast"]["mean"]), slow
