"""The Gymnasium environments: the checker, determinism, and agreement with ``anytime evaluate``."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from anytime_learning.agents.decision import DecisionMaker
from anytime_learning.agents.defaults import default_strategies
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.peer.env import SPEED_VALUES, TURN_RAD, TrackingEnv, TrackingVecEnv, action_of
from anytime_learning.experiments.runtime.evaluate import evaluate


@pytest.mark.parametrize("world", ["model", "physics"])
def test_gymnasium_env_checker_passes(world) -> None:
    check_env(TrackingEnv(load("normal"), world), skip_render_check=True)


@pytest.mark.parametrize("world", ["model", "physics"])
def test_same_seed_same_rollout(world) -> None:
    def play(seed: int) -> list:
        env = TrackingVecEnv(load("normal"), world, num_envs=8)
        rng = np.random.default_rng(5)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(2 * 20):  # two batches of episodes, through the autoreset
            obs, r, term, trunc, _ = env.step(rng.integers(0, 35, 8))
            out += [obs, r, term]
        return out

    a, b, c = play(3), play(3), play(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


@pytest.mark.parametrize("world", ["model", "physics"])
def test_a_rule_strategy_played_through_the_env_earns_what_evaluate_gives(world) -> None:
    sc, n, seed = load("normal"), 50, 7
    strategy = default_strategies()[0]
    env = TrackingVecEnv(sc, world, num_envs=n)
    policy = DecisionMaker([strategy], sc.learning.decision).policy(np.zeros(n, np.int64), sc.world.task.steps, record=True)
    obs, _ = env.reset(seed=seed)
    policy.reset(n)
    seen = []
    for t in range(sc.world.task.steps):
        seen.append(obs)
        turn, speed = policy.act(env.episodes.readings())
        a = action_of(np.abs(turn[:, None] - TURN_RAD).argmin(1), np.abs(speed[:, None] - SPEED_VALUES).argmin(1))
        obs, reward, done, _, info = env.step(a)
        assert done.all() == (t == sc.world.task.steps - 1)
    np.testing.assert_array_equal(reward, evaluate([strategy], sc, world, n, seed).payoffs[0])
    np.testing.assert_array_equal(np.stack(seen), np.stack(policy.sensed).transpose(0, 2, 1))  # what the rules saw


def test_bad_actions_are_refused() -> None:
    env = TrackingVecEnv(load("normal"), "model", num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0..34"):
        env.step(np.array([0, 35]))
    for bad in (np.array([1.5, 0.0]), np.array(["a", "b"]), np.array([None, 1]), np.array([True, False])):
        with pytest.raises(ValueError, match="whole numbers in 0..34"):
            env.step(bad)


def test_one_episode_waits_for_reset_after_it_ends() -> None:
    env = TrackingEnv(load("normal"), "model")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=1)
    done = False
    while not done:
        _, _, done, _, _ = env.step(np.int64(3))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(3)
    env.reset()
    env.step(3)


def test_stable_baselines3_env_checker_passes_where_it_is_installed() -> None:
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(TrackingEnv(load("normal"), "model"), warn=False)


def test_peer_command_runs_on_a_tiny_budget_where_the_rl_extra_is_installed(tmp_path, capsys) -> None:
    pytest.importorskip("stable_baselines3")
    import json

    from anytime_learning.experiments.cli.commands import main

    argv = ["peer", "--budget-s", "7", "--eval-every-s", "1", "--recover-s", "1", "--envs", "8", "--out", str(tmp_path)]
    assert main([*argv, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    peer = json.loads((tmp_path / "peer.json").read_text())
    for who in ("ppo", "samuel"):
        assert res[who]["final"] == peer[who]["curve"][-1] and 0 <= res[who]["final"]["physics"] <= 1
        assert set(res[who]["time_to"]) == {"0.75", "0.85", "0.9", "0.95"}
        assert res["recovery"][who]["final"] == peer["recovery"][who]["curve"][-1]
    calib = peer["calibration_s"]
    assert 0 < calib and peer["model"] == "calibrate"
    end = max(7.0, calib)  # a loaded machine can take longer to calibrate than the whole budget: then nothing is learned
    for who in ("ppo", "samuel"):  # one budget each, the calibration inside it
        assert peer[who]["curve"][0]["train_s"] == pytest.approx(calib, abs=0.2)
        assert end <= peer[who]["final"]["train_s"] <= end + 0.8
    rows = (tmp_path / "curve.csv").read_text().splitlines()
    assert len(rows) == 1 + sum(len(peer[w]["curve"]) + len(peer["recovery"][w]["curve"]) for w in ("ppo", "samuel"))
    assert (tmp_path / "peer.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["peer", "--budget-s", "nan", "--out", str(tmp_path)]) == 2
    assert main(["peer", "--move-to", "450", "--out", str(tmp_path)]) == 2


def test_the_ceiling_race_lets_both_learners_practise_in_physics(tmp_path, capsys) -> None:
    """``anytime peer --model physics``: no model is made, both practise in physics before and after the move (the
    written config says so), and PPO steps the physics env (SAMUEL's side: test_learning's practise_in test)."""
    pytest.importorskip("stable_baselines3")
    import json

    from anytime_learning.experiments.cli.commands import main
    from anytime_learning.experiments.peer import ppo

    argv = ["peer", "--budget-s", "3", "--eval-every-s", "1", "--recover-s", "1", "--envs", "8", "--model", "physics"]
    assert main([*argv, "--out", str(tmp_path), "--json"]) == 0
    peer = json.loads((tmp_path / "peer.json").read_text())
    assert peer["model"] == "physics" and peer["learned_on"] == {"model": "physics"} and peer["calibration_s"] < 0.5
    assert peer["config"]["world"] == "physics"
    assert all(0 <= peer[w]["final"]["physics"] <= 1 for w in ("ppo", "samuel"))
    assert all(0 <= peer["recovery"][w]["final"]["physics"] <= 1 for w in ("ppo", "samuel"))
    net = ppo.make(load("normal"), ppo.PeerConfig(num_envs=4, world="physics"), 0)
    assert net.get_env().get_attr("world") == ["physics"] * 4


def test_scoring_samuel_during_the_race_leaves_its_learning_untouched() -> None:
    from anytime_learning.experiments.peer.race import samuel_phase
    from anytime_learning.experiments.runtime.build import new_learner
    from anytime_learning.experiments.studies.learn import advance

    sc = load("normal")
    raced, alone = new_learner(sc, 3), new_learner(sc, 3)
    curve = samuel_phase(raced, sc, 0.5, 0.1, 50, 0)
    for _ in range(raced.state.generation):
        advance(alone)
    assert len(curve) >= 3 and curve[-1]["generation"] == raced.state.generation > 0
    assert [c["train_s"] for c in curve] == sorted(c["train_s"] for c in curve) and curve[-1]["train_s"] >= 0.5
    assert all(0 <= c["physics"] <= 1 for c in curve)
    assert raced.rng.bit_generator.state == alone.rng.bit_generator.state  # scoring drew nothing from its generator
    assert raced.state.best.score == alone.state.best.score


def test_registered_env_and_vector_entry_point() -> None:
    import gymnasium as gym

    env = gym.make("anytime_learning.experiments.peer.env:anytime_learning/Tracking-v0", world="physics")
    check_env(env.unwrapped, skip_render_check=True)
    vec = gym.make_vec("anytime_learning/Tracking-v0", num_envs=16, vectorization_mode="vector_entry_point", world="model")
    assert isinstance(vec, TrackingVecEnv) and vec.num_envs == 16
    obs, _ = vec.reset(seed=7)
    assert obs.shape == (16, 6)


@pytest.mark.parametrize("order", ["anytime_learning, gymnasium", "gymnasium, anytime_learning"])
def test_importing_the_package_registers_the_env_in_either_order(order) -> None:
    """``import anytime_learning`` registers the environment with Gymnasium without importing it: now if Gymnasium
    is loaded, otherwise once it is."""
    import subprocess
    import sys

    code = (f"import sys\nimport {order}\nimport gymnasium as gym\n"
            "env = gym.make('anytime_learning/Tracking-v0', world='physics')\nobs, _ = env.reset(seed=3)\n"
            "print(obs.shape)")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "(6,)", r.stderr


def test_importing_the_package_loads_nothing_heavy() -> None:
    import subprocess
    import sys

    code = ("import sys, anytime_learning as al\nprint(sorted(m for m in ('numpy', 'numba', 'pymunk', 'gymnasium', "
            "'scipy', 'anytime_learning.experiments.api') if m in sys.modules))\nprint(callable(al.learn))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:2] == ["[]", "True"], r.stdout


def test_a_probe_before_the_import_still_registers_and_leaves_the_loader_whole() -> None:
    import subprocess
    import sys

    code = ("import importlib.util, anytime_learning\nimportlib.util.find_spec('gymnasium')\nimport gymnasium as gym\n"
            "import importlib.resources as r, copy\ncopy.copy(gym.__spec__.loader)\n"
            "print('anytime_learning/Tracking-v0' in gym.registry, "
            "r.files('gymnasium').joinpath('__init__.py').is_file())")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "True True", r.stderr
