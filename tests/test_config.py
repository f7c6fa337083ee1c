"""Bad input is one line naming the file and the key, never a traceback."""

import subprocess
import sys

import pytest

from anytime_learning.experiments.config.scenario import dump, load
from anytime_learning.experiments.config.schema import ConfigError

BAD = [
    (
        "world:\n  physics:\n    ideal:\n      tracker:\n        max_turn_rate_deg: fast\n",
        "world.physics.ideal.tracker.max_turn_rate_deg",
    ),
    ("world:\n  physics:\n    effects:\n      wind: {}\n", "world.physics.effects.wind"),
    ("world:\n  task: {detection_p0: 3}\n", "world.task.detection_p0"),
    ("world:\n  task: {steps: 2.5}\n", "world.task.steps"),
    ("world:\n  physics:\n    effects:\n      current: {velocity: [1]}\n", "world.physics.effects.current.velocity"),
    ("world:\n  model:\n    extensions:\n      drag: {coefficient: -1}\n", "world.model.extensions.drag.coefficient"),
    ("seeds: 3\n", "seeds"),
    ("world: [1, 2]\n", "world"),
    ("world:\n  task: {placement_min: 2000}\n", "world.task.placement_min"),
    ("world: {task: {steps: 3}\n", "line"),
]


@pytest.mark.parametrize("text,key", BAD)
def test_bad_scenario_names_file_and_key(tmp_path, text, key) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        load(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}: {key}") and "\n" not in msg


def test_cli_reports_one_line_and_exit_code_2(tmp_path) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(BAD[0][0])
    r = subprocess.run(
        [sys.executable, "-m", "anytime_learning.experiments.cli", "evaluate", "--scenario", str(f), "--episodes", "5"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert "world.physics.ideal.tracker.max_turn_rate_deg" in r.stderr


def test_resolved_config_round_trips(tmp_path) -> None:
    s = load("normal")
    f = tmp_path / "resolved.yaml"
    f.write_text(dump(s))
    assert load(f) == s


def test_effects_and_extensions_load(tmp_path) -> None:
    f = tmp_path / "fx.yaml"
    f.write_text(
        "world:\n  physics:\n    effects:\n      current: {velocity: [10, -5]}\n      drag: {coefficient: 0.1}\n"
        "  model:\n    extensions:\n      speed_lag: {tracker: 1.0, target: 0.5}\n"
    )
    s = load(f)
    assert s.world.physics.effects.active() == ["current", "drag"]
    assert s.world.physics.effects.current.velocity == (10.0, -5.0)
    assert s.world.model.extensions.speed_lag.tracker == 1.0
