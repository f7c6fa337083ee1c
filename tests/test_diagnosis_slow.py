"""The diagnosis's experiment checks, from the plain model with the default settings a user gets
(``anytime diagnose SCENARIO``), on the matrices ``anytime study-diagnosis`` runs
(``experiments/studies/diagnosis_matrix.py``), privileged and from a deployment's record. About 12 minutes on 2 cores, so
marked slow."""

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


@pytest.fixture(scope="module")
def withheld() -> list[dict]:
    return run("withheld")


def test_every_effect_withheld_is_unexplained_and_discovered(withheld) -> None:
    res = withheld
    assert np.mean([not r["explained"] for r in res]) >= 0.9, [(r["spec"], r["explained"]) for r in res]
    for name in ("current", "sensor_bias", "drag"):
        for r in (r for r in res if name in r["spec"]):
            assert sum(d["heldout_closure"] for d in r["discovered"]) >= 0.5, (r["spec"], r["discovered"])


def _form(name: str, value: object, r: dict) -> bool:
    """Does the residual made of what was discovered for a withheld ``name`` of ``value`` (its terms refitted through
    the model's step, as the model applies them) have the effect's own form?"""
    res = r["residual"]
    term = lambda variable, t: res.get(variable, {}).get(t, 0.0)
    if name == "current":  # a constant world-frame velocity of both agents, about the current's
        return all(abs(term(f"{a}.{ax}", "const") - value[k]) <= 0.05 * np.hypot(*value) + 1.0
                   for a in ("tracker", "target") for k, ax in enumerate(("dx", "dy")))  # fmt: skip
    if name == "drag":  # a loss in proportion to the speed
        return any(term(f"{a}.speed", "v") < 0.0 for a in ("tracker", "target"))
    if name == "actuation_delay":  # the tracker's command as many steps before as the delay
        prev = [term(f"tracker.{v}", t) for v, t in (("dx", "cmd_prev"), ("dy", "cmd_prev"), ("heading", "v_turn_prev"),
                                                      ("speed", "v_cmd_prev"))]  # fmt: skip
        return res.get("tracker.lag", {}).get("steps") == value and max(prev) > 0.0
    if name == "lateral_slip":  # sideways velocity kept, on both axes
        return all(term(f"tracker.{ax}", "lat") > 0.0 for ax in ("dx", "dy"))
    if name == "sensor_bias":  # a constant on the range reading, about the bias
        return abs(term("tracker.range_reading", "const") - value) <= 0.05 * abs(value) + 2.0
    raise AssertionError(name)


@pytest.mark.parametrize("name", ["current", "drag", "actuation_delay", "lateral_slip", "sensor_bias"])
def test_each_effect_withheld_comes_back_in_its_own_form_in_at_most_three_terms(withheld, name: str) -> None:
    rows = [r for r in withheld if name in r["spec"]]
    for r in rows:
        assert all(len(d["coefficients"]) <= 3 for d in r["discovered"]), r["discovered"]
    wrong = [(r["spec"], r["seed"], r["residual"]) for r in rows if not _form(name, r["spec"][name], r)]
    assert not wrong, wrong


def test_pairs_are_both_found_and_no_third() -> None:
    res = run("pairs")
    assert all(set(r["named"]) == set(r["spec"]) for r in res), [(r["spec"], r["named"]) for r in res]


def test_from_a_deployments_record_the_matrices_meet_their_targets() -> None:
    """Observable mode (poses with 5 units and 1 deg of noise, 5% missing): each effect named alone in >= 95% of its
    cases, intervals holding the truth in >= 90%, <= 5% of controls naming anything, >= 90% of withheld effects
    unexplained."""
    from anytime_learning.monitor.config import ObservationConfig

    o = ObservationConfig(position_sd=5.0, heading_sd_deg=1.0, pose_every=1, dropout=0.05)
    blind = run("blind", observation=o)
    for name in {next(iter(r["spec"])) for r in blind}:
        rows = [r for r in blind if set(r["spec"]) == {name}]
        assert np.mean([set(r["named"]) == {name} for r in rows]) >= 0.95, [(r["spec"], r["seed"], r["named"]) for r in rows]
    covered = [c for r in blind for c in r["covered"].values()]
    assert np.mean(covered) >= 0.9, [(r["spec"], r["seed"], r["intervals"]) for r in blind if not all(r["covered"].values())]
    controls = run("controls", observation=o)
    assert np.mean([bool(r["named"]) for r in controls]) <= 0.05, [r["named"] for r in controls]
    withheld = run("withheld", observation=o)
    assert np.mean([not r["explained"] for r in withheld]) >= 0.9, [(r["spec"], r["explained"]) for r in withheld]
