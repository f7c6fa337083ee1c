"""The paper's result per segment, two studies compared, and segments that change the target's turns."""

import dataclasses
import json

import numpy as np
import pytest

from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.config.anytime import Segment
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.loop.anytime import run
from anytime_learning.experiments.studies.segments import compare, recovery_blocks, segments
from tests.conftest import on_ideal

SCHEDULE = [{"first": 1, "last": 40, "mean": 250.0, "sd": 33.3}, {"first": 41, "last": 80, "mean": 450.0, "sd": 10.0}]


def summary(a: list[list[float]], z: list[list[float]]) -> dict:
    """A results.json with 8 blocks of 10 episodes; ``a`` and ``z`` are (runs, blocks) scores."""
    from anytime_learning.experiments.studies.lesion import welch

    blocks = []
    for b in range(8):
        ra, rz = [r[b] for r in a], [r[b] for r in z]
        blocks.append({"first_episode": 10 * b + 1, "anytime": {"mean": float(np.mean(ra)), "runs": ra},
                       "baseline": {"mean": float(np.mean(rz)), "runs": rz},
                       "p_values": {"anytime vs baseline": welch(ra, rz)}})  # fmt: skip
    return {"schedule": SCHEDULE, "block": 10, "blocks": blocks, "conditions": ["anytime", "baseline"]}


def test_segments_count_the_second_half_blocks_ahead_and_significant() -> None:
    base = [[0.5] * 8, [0.52] * 8, [0.48] * 8]
    ahead = [[0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.9, 0.55], [0.52, 0.52, 0.52, 0.52, 0.52, 0.52, 0.92, 0.5],
             [0.48, 0.48, 0.48, 0.48, 0.48, 0.48, 0.88, 0.5]]  # fmt: skip
    s = summary(ahead, base)
    seg = segments(SCHEDULE, 10, s["blocks"], ["anytime", "baseline"])
    assert [x["second_half_blocks"] for x in seg] == [2, 2]
    assert seg[0]["second_half"]["anytime vs baseline"] == {"ahead": 0, "significant": 0}  # equal is not ahead
    assert seg[1]["second_half"]["anytime vs baseline"] == {"ahead": 2, "significant": 1}  # 0.90 vs 0.50; 0.517 vs 0.50 is not


def test_recovery_counts_blocks_to_the_level_before_the_change() -> None:
    x = np.array([0.2, 0.8, 0.9, 0.3, 0.5, 0.84, 0.9])
    assert recovery_blocks(x, slice(0, 3), slice(3, 7), 0.05) == 3  # level 0.85: 0.84 is within 0.05
    assert recovery_blocks(x, slice(0, 3), slice(3, 5), 0.05) is None


def test_compare_gives_means_p_values_and_recovery_per_segment() -> None:
    fast = [[0.8, 0.8, 0.8, 0.8, 0.7, 0.8, 0.8, 0.8], [0.8, 0.8, 0.8, 0.81, 0.72, 0.8, 0.8, 0.8]]
    slow = [[0.8, 0.8, 0.8, 0.8, 0.3, 0.4, 0.5, 0.6], [0.8, 0.8, 0.8, 0.81, 0.32, 0.41, 0.52, 0.6]]
    rows = compare(summary(fast, fast), summary(slow, slow), "anytime", ("case", "paper"))
    assert rows[0]["segment"]["case"] == pytest.approx(0.80125) and "recovery_blocks" not in rows[0]
    assert rows[1]["recovery_blocks"]["case"]["runs"] == [2, 2]
    assert rows[1]["recovery_blocks"]["paper"] == {"runs": [None, None], "mean": None, "recovered": "0/2"}
    assert rows[1]["second_half"]["p_value"] < 0.05


def test_compare_command_refuses_studies_of_different_schedules(tmp_path, capsys) -> None:
    a, b = summary([[0.5] * 8] * 2, [[0.5] * 8] * 2), summary([[0.6] * 8] * 2, [[0.5] * 8] * 2)
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "results.json").write_text(json.dumps(a))
    other = [{**SCHEDULE[0], "last": 30}, {**SCHEDULE[1], "first": 31}]
    (tmp_path / "b.json").write_text(json.dumps({**b, "schedule": other}))
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "b.json: schedule: differs" in err
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b.json"), "--labels", "x,y", "--out", str(tmp_path / "c")]) == 0
    assert "| 41-80 | mean 450, sd 10 | 0.500 | 0.600 |" in capsys.readouterr().out
    assert json.loads((tmp_path / "c" / "compare.json").read_text())["labels"] == ["x", "y"]
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "bad.json")]) == 2
    assert "bad.json: <top>: not a study's results" in capsys.readouterr().err


def test_a_segment_with_its_own_turn_range_is_what_the_target_plays_and_the_turn_monitor_sees() -> None:
    sc = on_ideal(load("turns"))  # the ideal target turns as commanded; the boat's rudder caps what it can show
    short = (Segment(1, 20, 250.0, 33.3), Segment(21, 60, 250.0, 33.3, max_turn_deg=180.0))
    ac = dataclasses.replace(sc.anytime, episodes=60, schedule=short, block_eval_episodes=50, record=False,
                             learning_episodes_per_executed=100)  # fmt: skip
    r = run(dataclasses.replace(sc, anytime=ac), "anytime", 0)
    turn = [e for e in r["restarts"] if e["episode"] > 20]
    assert turn and turn[0]["max_turn_deg"] > 120.0, r["restarts"]  # the monitor measured the wider range
    assert all(e["episode"] > 20 for e in r["restarts"])  # and nothing before the change
