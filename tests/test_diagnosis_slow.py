"""The diagnosis's experiment checks, from the plain model with the default settings a user gets
(``anytime diagnose SCENARIO``), on the matrices ``anytime study-diagnosis`` runs
(``experiments/studies/diagnosis_matrix.py``). About 15 minutes on 2 cores, so marked slow."""

import numpy as np
import pytest

from anytime_learning.experiments.studies.diagnosis_matrix import run

pytestmark = pytest.mark.slow


def test_blind_matrix_each_effect_alone_at_three_magnitudes() -> None:
    res = run("blind")
    right = [set(r["named"]) == set(r["spec"]) for r in res]
    assert np.mean(right) >= 0.95, [(r["spec"], r["named"]) for r in res if set(r["named"]) != set(r["spec"])]
    assert min(r["closure"] for r in res) >= 0.7  # (its speed is measured by anytime study-diagnosis, not here)


def test_no_effect_controls_name_nothing_beyond_the_built_in_limits() -> None:
    res = run("controls")
    assert sum(not r["named"] for r in res) >= 19, [r["named"] for r in res]
    assert sum(r["explained"] for r in res) >= 19


def test_every_effect_withheld_is_unexplained_and_discovered() -> None:
    res = run("withheld")
    assert np.mean([not r["explained"] for r in res]) >= 0.9, [(r["spec"], r["explained"]) for r in res]
    for name in ("current", "sensor_bias", "drag"):
        for r in (r for r in res if name in r["spec"]):
            assert sum(d["heldout_closure"] for d in r["discovered"]) >= 0.5, (r["spec"], r["discovered"])


def test_pairs_are_both_found_and_no_third() -> None:
    res = run("pairs")
    assert all(set(r["named"]) == set(r["spec"]) for r in res), [(r["spec"], r["named"]) for r in res]
