"""Tests that hold the headline results: the paper's direction after the fast shifts (a reduced Table 1, default
suite) and the boat's learning curve in physics (slow), each at the figure it gave minus a margin.

The margins are not fitted to pass: the reduced Table 1 gave anytime 0.50-0.59 against the baseline's 0.23-0.36 in
the fast segments' second halves with 4, 6 and 8 seeds (every block significant); the learning curve is the
README's 0.872 / 0.935 / 0.930, and the model's cost at 1600 generations its +0.004, rerun with the same seeds.
"""

import json

import pytest

from anytime_learning.experiments.cli.commands import main


def test_a_quick_table1_keeps_the_papers_direction_after_the_fast_shifts(tmp_path) -> None:
    out = tmp_path / "t1"
    assert main(["run", "--quick", "--seeds", "6", "--no-record", "--out", str(out)]) == 0
    segments = json.loads((out / "results.json").read_text())["segments"]
    fast = [s for s in segments if s["env"]["mean"] >= 400]
    assert len(fast) == 2, [s["env"] for s in segments]
    for s in fast:
        lead = s["anytime"]["second_half_mean"] - s["baseline"]["second_half_mean"]
        tally = s["second_half"]["anytime vs baseline"]
        assert lead >= 0.1, (s["env"], lead)
        assert tally["ahead"] == tally["significant"] == s["second_half_blocks"], (s["env"], tally)


@pytest.mark.slow
def test_the_boat_learning_curve_holds_its_physics_figures_and_the_model_costs_it_little() -> None:
    """`anytime study-learning ceiling --seeds 5 --generations 100,400,1600` on the boat. Its model arm is the
    learning curve, calibrated and refitted as ``anytime learn`` is: the README's physics scores less 0.03, and no
    seed's model flattering it by over 0.05. Its physics arm (SAMUEL practising in the physics world itself) gains
    over the model arm, or loses to it, no more than 0.03 at 1600 generations, on the mean: the README's "the model costs SAMUEL
    nothing material on the boat" (it measured +0.004)."""
    from anytime_learning.experiments.config.scenario import load
    from anytime_learning.experiments.studies import learning as ls
    from anytime_learning.experiments.studies.learn import with_model

    sc, _, calibration = with_model(load("normal"), "calibrate", None, 0)
    res = ls.ceiling_study(sc, seeds=5, generations=[100, 400, 1600], workers=2, calibration=calibration)
    score = {g: arms["model"] for g, arms in res["physics_score_at"].items()}
    for g, readme in (("100", 0.872), ("400", 0.935), ("1600", 0.930)):
        assert score[g]["mean"] >= readme - 0.03, (g, score[g])
    gaps = [m - p for m, p in zip(res["model_score_at"]["1600"]["model"]["runs"], score["1600"]["runs"], strict=True)]
    assert max(gaps) <= 0.05, gaps
    assert abs(res["model_cost_at"]["1600"]["mean"]) <= 0.03, res["model_cost_at"]["1600"]
    assert res["physics_score_at"]["1600"]["physics"]["runs"] != score["1600"]["runs"]  # two arms, not one twice
