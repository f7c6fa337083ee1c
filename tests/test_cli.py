"""Smoke tests of every entry point on a tiny budget, and the task calibration."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr

from anytime_learning.agents.defaults import default_strategies, random_strategy
from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.runtime.evaluate import evaluate


def test_evaluate_json(capsys) -> None:
    assert main(["evaluate", "--strategy", "default", "--episodes", "50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 50 and 0.0 <= out["mean_payoff"] <= 1.0 and out["stderr"] > 0
    assert [s["name"] for s in out["strategies"]] == [d.name for d in default_strategies()]


def test_evaluate_strategy_file_and_random(tmp_path, capsys) -> None:
    from anytime_learning.agents.rules import dump

    f = tmp_path / "s.yaml"
    f.write_text(dump(default_strategies()[1]))
    assert main(["evaluate", "--strategy", str(f), "--episodes", "40", "--world", "model", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["evaluate", "--strategy", "default:pursue-slow", "--episodes", "40", "--world", "model", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["mean_payoff"] == b["mean_payoff"]
    assert main(["evaluate", "--strategy", "random", "--episodes", "40", "--json"]) == 0
    assert 0.0 <= json.loads(capsys.readouterr().out)["mean_payoff"] <= 1.0


def test_bench_reports_throughput(capsys) -> None:
    assert main(["bench", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cores"] == os.cpu_count()
    # the figures are what they say: 1000 episodes x 20 steps per batch, best no slower than the median
    assert out["model_agent_steps_per_s"] * out["model_generation_eval_s"] == pytest.approx(20_000)
    assert out["physics_agent_steps_per_s"] * out["physics_batch_s"] == pytest.approx(20_000)
    assert out["model_agent_steps_per_s_best"] >= out["model_agent_steps_per_s"]
    assert out["physics_agent_steps_per_s_best"] >= out["physics_agent_steps_per_s"]
    assert out["hundred_generations_s"] == pytest.approx(100 * out["generation_s"]) and out["physics_substeps"] == 8
    assert out["chipmunk_agent_steps_per_s"] > out["physics_agent_steps_per_s"]  # the engine alone does less


def test_record_contains_the_episode(tmp_path) -> None:
    f = tmp_path / "ep.rrd"
    assert main(["evaluate", "--episodes", "20", "--record", str(f), "--record-episodes", "3"]) == 0
    store = rr.chunk.RrdReader(str(f)).stream().collect()
    rows: dict[str, int] = {}
    for chunk in store.stream():
        rows[str(chunk.entity_path)] = rows.get(str(chunk.entity_path), 0) + chunk.to_record_batch().num_rows
    for e in ("/world/tracker", "/world/target", "/world/tracker_path", "/world/detection_radius",
              "/world/tracking_distance", "/sensors/raw/range/range", "/sensors/raw/angles/bearing_deg",
              "/sensors/coarse/bearing", "/decision"):  # fmt: skip
        assert e in rows, e
    # the first 3 episodes of each of the 3 default strategies
    assert rows["/world/tracker"] == 3 * 3 * 21 and rows["/decision"] == 3 * 3 * 20
    assert not list(tmp_path.glob(".*.tmp"))


def test_rerun_verifies_the_recording_offline(tmp_path) -> None:
    f = tmp_path / "ep.rrd"
    assert main(["evaluate", "--episodes", "5", "--record", str(f), "--record-episodes", "2"]) == 0
    env = {**os.environ, "HOME": str(tmp_path)}
    exe = os.path.join(os.path.dirname(sys.executable), "rerun")
    exe = exe if os.path.exists(exe) else shutil.which("rerun")  # rerun-sdk installed outside this environment
    r = subprocess.run([exe, "rrd", "verify", str(f)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr


def test_calibration_in_the_physics_world(normal) -> None:
    """DESIGN.md section 3: random <= ~0.25, defaults 0.4-0.6, normal case, 1000 episodes."""
    n = 1000
    rng = np.random.default_rng(123)
    rand = evaluate([random_strategy(rng) for _ in range(n)], normal, "physics", n, seed=1, one_per_episode=True)
    assert rand.mean <= 0.25 + 2 * rand.stderr, rand.mean
    scores = evaluate(default_strategies(), normal, "physics", n, seed=1).per_strategy()
    for strategy, (m, _) in zip(default_strategies(), scores, strict=True):
        assert 0.4 <= m <= 0.6, (strategy.name, m)


def test_the_learn_line_names_the_model_it_learned_on() -> None:
    from anytime_learning.experiments.cli.commands import _learned_on

    assert _learned_on({"model": "plain"}) == "plain model"
    assert _learned_on({"model": "calibrate", "effects": {"speed_lag": {}}, "calibration_episodes": 30}) == "calibrated model"
    nothing = _learned_on({"model": "calibrate", "effects": {}, "calibration_episodes": 3})
    assert nothing.startswith("plain model") and "3 episodes fitted nothing" in nothing
