"""``anytime learn --model calibrate`` refits its model on the learned strategy's physics episodes."""

import json

import numpy as np
import pytest
import yaml

from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.experiments.studies.calibration import Calibration

# small enough for the default suite: a short diagnosis over three candidates, refits at generations 2 and 4
TINY = {
    "extends": "normal",
    "learning": {"population": 8, "episodes": 6},
    "diagnosis": {"candidates": ["speed_lag", "turn_rate_limit", "acceleration_limit"]},
    "monitor": {"calibration": {"refit_first": 2, "refit_factor": 2}},
}


@pytest.fixture
def tiny(tmp_path):
    f = tmp_path / "tiny.yaml"
    f.write_text(yaml.safe_dump(TINY))
    return f


def _learn(scenario, out, generations, *more) -> int:
    return main(["learn", "--scenario", str(scenario), "--generations", str(generations), "--out", str(out),
                 "--calibration-episodes", "8", "--quiet", *more])  # fmt: skip


def test_a_refit_hands_the_learner_the_model_fitted_to_every_logged_episode(tiny) -> None:
    sc = load(tiny)
    cal = Calibration(sc, 8, 0)
    first = cal.model
    learner = new_learner(sc, 3)
    for _ in range(2):
        learner.step()
    rec = cal.refit(learner, learner.config.adopt_episodes, 3)
    assert rec["generation"] == 2 and rec["episodes"] == 16  # the defaults' 8 and the learned strategy's 8
    assert cal.strategies[-1].name == "learned-2" and len(cal.played) == 1
    assert learner.model is cal.model
    assert learner.model != first  # refitted on different data, the fitted values move
    assert not cal.pending(2) and not cal.pending(3) and cal.pending(4)


def test_learn_resumed_across_refits_is_the_run_made_at_once(tiny, tmp_path, capsys) -> None:
    """A saved state is from before its own generation's refit: resuming replays the earlier refits from
    ``refits.json`` and makes that one again, so 3, then 5 and then 6 generations answer as 6 at once."""
    assert _learn(tiny, tmp_path / "once", 6) == 0
    for g in (3, 5, 6):
        assert _learn(tiny, tmp_path / "twice", g, *(["--resume"] if g > 3 else [])) == 0
    for f in ("best.yaml", "state.npz", "curve.csv", "refits.json"):
        assert (tmp_path / "once" / f).read_bytes() == (tmp_path / "twice" / f).read_bytes(), f
    learned = json.loads((tmp_path / "once" / "learn.json").read_text())
    info = learned["learned_on"]
    assert [r["generation"] for r in info["refits"]] == [2, 4]
    assert [r["episodes"] for r in info["refits"]] == [16, 24]
    # config.yaml holds the model learned on last, so the model score can be checked against it
    once = tmp_path / "once"
    assert main(["evaluate", "--strategy", str(once / "best.yaml"), "--scenario", str(once / "config.yaml"),
                 "--episodes", "1000", "--world", "model", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["mean_payoff"] == learned["model_score"]


def test_refits_can_be_turned_off(tmp_path) -> None:
    f = tmp_path / "off.yaml"
    f.write_text(yaml.safe_dump({**TINY, "monitor": {"calibration": {"refit_first": 0}}}))
    assert _learn(f, tmp_path / "out", 5) == 0
    assert json.loads((tmp_path / "out" / "learn.json").read_text())["learned_on"]["refits"] == []
    assert not (tmp_path / "out" / "refits.json").exists()


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (lambda d: d["played"][0].update(generation=3), "played[0].generation: 3"),
        (lambda d: d.update(kind="other"), "not a refits file"),
        (lambda d: d.update(seed=99), "episodes, seed"),
        (lambda d: d["played"][0].update(strategy={"rules": "x"}), "played[0].strategy"),
        (lambda d: d.update(played=[]), "a state at generation 5 comes after refits at [2, 4]"),
        (lambda d: d["played"].pop(0), "refits at [4]"),
        (lambda d: d["played"][1].update(learner_seed=-1), "played[1].learner_seed"),
        (lambda d: d["played"][0].update(learner_seed=5), "played[0].learner_seed: 5; this run's is 0"),
        (lambda d: d.update(tag="0" * 16), "tag: the refits of another run"),
    ],
)
def test_a_tampered_refits_file_is_one_line_and_changes_nothing(tiny, tmp_path, capsys, edit, says) -> None:
    out = tmp_path / "out"
    assert _learn(tiny, out, 5) == 0
    data = json.loads((out / "refits.json").read_text())
    edit(data)
    (out / "refits.json").write_text(json.dumps(data))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert _learn(tiny, out, 8, "--resume") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "refits.json" in err and says in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_refit_settings_out_of_range_are_one_line(tmp_path, capsys) -> None:
    for bad in ({"refit_first": -1}, {"refit_factor": 1}, {"refit_factor": "x"}, {"refits": 2}):
        f = tmp_path / "bad.yaml"
        f.write_text(yaml.safe_dump({"extends": "normal", "monitor": {"calibration": bad}}))
        assert main(["learn", "--scenario", str(f), "--generations", "1", "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "monitor.calibration" in err, err


def test_each_learner_seed_refits_on_episodes_of_its_own(tiny) -> None:
    sc = load(tiny)
    a, b, c = Calibration(sc, 8, 0), Calibration(sc, 8, 0), Calibration(sc, 8, 0)
    learners = [new_learner(sc, 1), new_learner(sc, 1), new_learner(sc, 1)]
    for lr in learners:
        for _ in range(2):
            lr.step()
    for cal, lr, seed in zip((a, b, c), learners, (1, 1, 2), strict=True):
        cal.refit(lr, 4, seed)
    assert np.array_equal(a.logs[-1].pos, b.logs[-1].pos)  # the same seeds: the same refit episodes
    assert not np.array_equal(a.logs[-1].noise_u, c.logs[-1].noise_u)  # another learner's seed: other draws
    assert not np.array_equal(a.logs[-1].noise_u, a.logs[0].noise_u[:8])  # and never the calibration's


def test_a_state_past_a_refit_without_its_refits_file_is_refused(tiny, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert _learn(tiny, out, 3) == 0
    (out / "refits.json").unlink()
    capsys.readouterr()
    assert _learn(tiny, out, 5, "--resume") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "refits.json: missing" in err and "generation 2" in err, err


def test_a_residual_that_mispredicts_the_learned_strategies_is_left_out(tiny) -> None:
    """The residual is chosen by one-step closure; a refit keeps it only if the learned strategies' held-out
    episodes, replayed in the model, stay as close to the physics world's range. A drift of 300 per step does not."""
    import dataclasses

    from anytime_learning.monitor.replay import EpisodeLog
    from anytime_learning.world.residual_terms import from_coefficients

    sc = load(tiny)
    cal = Calibration(sc, 8, 0)
    learner = new_learner(sc, 3)
    for _ in range(2):
        learner.step()
    cal.refit(learner, learner.config.adopt_episodes, 3)
    ho = EpisodeLog.concat(list(cal.logs))
    ho = ho.subset(np.arange(1, ho.n, 2))
    drifting = dataclasses.replace(cal.model, residual=from_coefficients({"tracker.dx": {"const": 300.0}}))
    g = cal.check_residual(drifting, ho)
    assert g["with"]["range_error"] > 2 * g["without"]["range_error"], g  # so the fit leaves that residual out
    kept = dataclasses.replace(cal.model, residual=from_coefficients({"tracker.dx": {"const": 0.0}}))
    g = cal.check_residual(kept, ho)  # a residual of nothing replays exactly as the model without one
    assert g["with"] == g["without"]  # so the fit keeps it (no worse)
    rec = cal.refits[-1]
    assert rec["residual_kept"] in (True, False) and (rec["residual_terms"] == 0 or rec["learned_replay"] is not None)
