"""The learner: suspend/resume, isolation from the physics world, restart populations, the command."""

import json
import subprocess
import sys

import numpy as np
import pytest

from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.learning import state
from anytime_learning.learning.config import Shares
from anytime_learning.world.params import TargetSpeed

FIELDS = ("lo", "hi", "turn", "speed", "mean", "var", "default", "age", "activity")


def same_population(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(getattr(x, f), getattr(y, f)) for x, y in zip(a, b, strict=True) for f in FIELDS)


def test_resume_at_40_of_100_gives_the_identical_final_population(normal, tmp_path) -> None:
    straight = new_learner(normal, seed=4)
    for _ in range(100):
        straight.step()
    first = new_learner(normal, seed=4)
    for _ in range(40):
        first.step()
    f = tmp_path / "state.npz"
    f.write_bytes(state.dumps(first))
    del first
    resumed = state.load(f, normal.learning, normal.world.task, normal.world.model)
    assert resumed.state.generation == 40
    while resumed.state.generation < 100:
        resumed.step()
    assert same_population(straight.state.population, resumed.state.population)
    assert straight.state.history == resumed.state.history
    assert straight.rng.bit_generator.state == resumed.rng.bit_generator.state


def test_the_learner_and_the_diagnosis_never_import_pymunk() -> None:
    """The learning system and the diagnosis see only the model and logged data, never the physics world."""
    mods = ["learning.samuel", "learning.state", "learning.operators", "monitor.diagnosis", "monitor.replay",
            "monitor.drift", "world.model"]  # fmt: skip
    code = ("import sys\n" + "".join(f"import anytime_learning.{m}\n" for m in mods)
            + "bad = sorted(m for m in sys.modules if m == 'pymunk' or m.startswith('anytime_learning.world.physics'))\n"
            + "assert not bad, bad\nprint(len([m for m in sys.modules if m.startswith('anytime_learning.')]))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) >= len(mods)  # the modules were really imported


def test_learning_improves_on_the_model(normal) -> None:
    learner = new_learner(normal, seed=1)
    for _ in range(30):
        learner.step()
    h = learner.extract_hypothesis()
    first = np.mean([r["mean"] for r in learner.state.history[:3]])
    assert h.score > first + 0.15, (h.score, first)


def test_restart_builds_the_configured_shares_and_remembers_the_epoch(normal) -> None:
    learner = new_learner(normal, seed=2)
    for _ in range(3):
        learner.step()
    old = [s.copy() for s in learner.state.population]
    learner.restart(TargetSpeed(450.0, 10.0))
    assert learner.state.epoch == 1 and len(learner.state.cases) == 1
    np.testing.assert_array_equal(learner.state.cases[0].key, [250.0, 33.3, 90.0])
    assert learner.target.mean == 450.0
    best = np.argsort(-learner.state.fitness, kind="stable")[:25]
    assert same_population([old[i] for i in best], learner.state.population[:25])  # half survive, best first
    case = learner.new_population(Shares(survivors=0.25, default=0.125, random=0.125, cases=0.5), old)
    assert same_population([learner.state.cases[0].strategy] * 25, case[:25])


def test_learn_command_writes_its_outputs(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["learn", "--generations", "12", "--out", str(out), "--json", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["generations"] == 12 and 0 <= res["model_score"] <= 1 and 0 <= res["physics_score"] <= 1
    for f in ("best.yaml", "curve.csv", "learn.json", "learn.rrd", "config.yaml", "state.npz"):
        assert (out / f).exists(), f
    # the model score is on the model it learned against (calibrated by default), saved in config.yaml
    assert main(["evaluate", "--strategy", str(out / "best.yaml"), "--scenario", str(out / "config.yaml"),
                 "--episodes", "1000", "--world", "model", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out)["mean_payoff"] == res["model_score"]
    assert len((out / "curve.csv").read_text().splitlines()) == 13
    # resuming a finished run to a later generation continues from the saved state
    assert main(["learn", "--generations", "15", "--out", str(out), "--resume", "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["generations"] == 15


def test_lamarckian_operators_never_grow_a_strategy_past_the_cap_even_without_delete(normal) -> None:
    import dataclasses

    lc = normal.learning
    lc = dataclasses.replace(lc, max_rules=16, random_rules=16, population=10, episodes=5,
                             operators=dataclasses.replace(lc.operators, lamarckian=True, delete=False))  # fmt: skip
    learner = new_learner(dataclasses.replace(normal, learning=lc), 0)
    for _ in range(15):
        learner.step()
        assert max(len(s) for s in learner.state.population) <= 16  # the default strategies start at 16
    assert sum(sum(v for k, v in h["operators"].items() if k in ("specialize", "generalize", "avoid", "merge"))
               for h in learner.state.history) > 0  # fmt: skip


@pytest.mark.parametrize(
    ("model", "expected"),
    [("plain", (0.9493333333333331, 0.8115)), ("calibrated", (0.8806666666666668, 0.8806666666666668))],
)
def test_a_short_run_scores_what_the_reference_code_scored(ideal, model: str, expected: tuple) -> None:
    """30 generations from seed 0, the best strategy scored on 300 episodes in both worlds: the figures the
    code gave before the compiled playout and operators (commit b65617c), on the ideal vehicle, which was the
    physics world then. The compiled paths and the boat's arrival change no result of the ideal preset."""
    import dataclasses

    from anytime_learning.experiments.runtime import evaluate as ev
    from anytime_learning.experiments.studies.learn import advance
    from anytime_learning.world.effects import Extensions, SpeedLag, TurnRateLimit
    from anytime_learning.world.params import ModelParams

    sc = ideal
    if model == "calibrated":
        ext = Extensions(speed_lag=SpeedLag(1.0, 0.5), turn_rate_limit=TurnRateLimit(45.0, 60.0))
        sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, model=ModelParams(extensions=ext)))
    learner = new_learner(sc, 0)
    for _ in range(30):
        advance(learner)
    got = tuple(ev.evaluate([learner.state.best.strategy], sc, w, 300, 1).mean for w in ("model", "physics"))
    assert got == pytest.approx(expected, abs=1e-9)


def test_learn_resumed_to_more_generations_is_the_run_made_to_them_at_once(tmp_path) -> None:
    """``anytime learn --generations 6`` then ``--resume --generations 12`` answers as ``--generations 12`` does: the
    saved state is the one the generations left, before the answer's extraction drew from the learner's stream."""
    from anytime_learning.experiments.cli.commands import main

    base = ["learn", "--scenario", "normal", "--model", "plain", "--quiet"]
    assert main([*base, "--generations", "12", "--out", str(tmp_path / "once")]) == 0
    assert main([*base, "--generations", "6", "--out", str(tmp_path / "twice")]) == 0
    assert main([*base, "--generations", "12", "--out", str(tmp_path / "twice"), "--resume"]) == 0
    for f in ("best.yaml", "state.npz", "curve.csv"):
        assert (tmp_path / "once" / f).read_bytes() == (tmp_path / "twice" / f).read_bytes(), f


def test_a_learner_practising_in_physics_scores_its_strategies_there(normal) -> None:
    """The ceiling study's physics arm: a fitness is the strategy's payoff in the physics world on the
    generation's episodes, and not the model's (which differs on the boat)."""
    from anytime_learning.agents.decision import DecisionMaker
    from anytime_learning.world.physics import PhysicsWorld
    from anytime_learning.world.rollout import rollout
    from anytime_learning.world.task import draw_noise

    world = PhysicsWorld(normal.world.physics)
    learner = new_learner(normal, seed=3)
    pop = [s.copy() for s in learner.state.population[:6]]
    steps = normal.world.task.steps

    def in_physics(state: dict, target: TargetSpeed) -> np.ndarray:
        """What ``learner.evaluate(pop, 20)`` plays from generator state ``state``, played in physics here."""
        twin = np.random.Generator(np.random.PCG64())
        twin.bit_generator.state = state
        noise = draw_noise(twin, 20, steps)
        policy = DecisionMaker(pop, normal.learning.decision).policy(np.repeat(np.arange(6), 20), steps, twin)
        return rollout(world, policy, normal.world.task, target, noise.repeat(6)).payoff.reshape(6, 20)

    start = learner.rng.bit_generator.state
    on_model, _ = learner.evaluate(pop, 20)
    learner.rng.bit_generator.state = start
    learner.practise_in(world)
    practised, _ = learner.evaluate(pop, 20)
    assert np.array_equal(practised, in_physics(start, normal.world.target))
    assert not np.array_equal(practised, on_model)
    # a restart on a new target (the ceiling race's recovery) goes on practising in physics
    learner.restart(TargetSpeed(450.0, 10.0))
    start = learner.rng.bit_generator.state
    after, _ = learner.evaluate(pop, 20)
    assert np.array_equal(after, in_physics(start, TargetSpeed(450.0, 10.0)))


def test_the_ceiling_study_runs_both_arms_on_the_same_seeds(capsys, tmp_path) -> None:
    """`anytime study-learning ceiling` on a tiny budget: both arms at every checkpoint, and the model's cost is
    the physics arm's physics score less the model arm's, seed by seed."""
    out = tmp_path / "ceiling"
    assert main(["study-learning", "ceiling", "--seeds", "2", "--generations", "3,6", "--workers", "1",
                 "--model", "plain", "--out", str(out)]) == 0  # fmt: skip
    res = json.loads((out / "ceiling.json").read_text())
    assert set(res["physics_score_at"]) == {"3", "6"}
    for g in ("3", "6"):
        arms = res["physics_score_at"][g]
        cost = [p - m for p, m in zip(arms["physics"]["runs"], arms["model"]["runs"], strict=True)]
        assert res["model_cost_at"][g]["runs"] == pytest.approx(cost)
        assert len(cost) == 2 and all(0 <= x <= 1 for a in arms.values() for x in a["runs"])
    assert res["physics_score_at"]["6"]["model"]["runs"] != res["physics_score_at"]["6"]["physics"]["runs"]
