"""The learner's experiment checks (issue "SAMUEL"): over 5 seeds, so marked slow (about 2 minutes).

Run with ``python3 -m pytest -m slow``.
"""

import pytest

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies import learning as ls
from anytime_learning.experiments.studies.learn import with_model

pytestmark = pytest.mark.slow


def test_normal_case_reaches_075_within_100_generations_and_beats_the_defaults() -> None:
    res = ls.curve_study(load("normal"), seeds=5, generations=[100], workers=2)
    mean = res["model_score"]["100"]["mean"]
    defaults = sum(res["defaults_model"].values()) / len(res["defaults_model"])
    assert mean >= 0.75, res["model_score"]
    assert mean >= defaults + 0.2, (mean, defaults)


@pytest.fixture(scope="module")
def specialisation() -> dict:
    """Learned as ``anytime study-learning specialisation`` learns by default: on the model calibrated to the physics
    world (the boat needs way to turn, which the plain model does not know), played in physics."""
    scenario, _, _ = with_model(load("normal"), "calibrate", seed=0)
    return ls.specialisation_study(scenario, seeds=5, generations=100, workers=2)["played_in"]


@pytest.fixture(scope="module")
def specialisation_plain() -> dict:
    return ls.specialisation_study(load("normal"), seeds=5, generations=100, workers=2)["played_in"]


def test_a_strategy_learned_fast_beats_the_normal_one_in_the_fast_case(specialisation) -> None:
    fast = specialisation["fast"]
    assert fast["fast"]["mean"] >= fast["normal"]["mean"] + 0.1, fast


def test_the_slow_case_rewards_its_own_strategy(specialisation) -> None:
    slow = specialisation["slow"]
    assert slow["slow"]["mean"] > max(slow["normal"]["mean"], slow["fast"]["mean"]), slow


@pytest.mark.xfail(
    strict=True,
    reason="learned on the plain model, the slow strategy is a slow one that the boat cannot steer: in the slow case "
    "it scores 0.906 against 0.916 for the normal one (5 seeds, 100 generations)",
)
def test_on_the_plain_model_the_slow_case_rewards_its_own_strategy_too(specialisation_plain) -> None:
    slow = specialisation_plain["slow"]
    assert slow["slow"]["mean"] > max(slow["normal"]["mean"], slow["fast"]["mean"]), slow
