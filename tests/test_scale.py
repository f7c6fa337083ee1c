"""``anytime bench --scale``'s pieces on a tiny budget: one measurement in a fresh process, and the tables."""

from anytime_learning.experiments.studies import scale


def test_a_generation_is_measured_in_a_fresh_process_with_its_memory() -> None:
    r = scale.measure("generation", 6, 2, 4)
    assert 0 < r["generation_s"] < 5 and r["main_mb"] > 50 and r["worker_mb"] == 0
    assert "at most 64 rules" in scale._generation(6, 2, 256)["skipped"]
    broken = scale.measure("no-such-kind")  # a child that fails: its last line comes back as the error
    assert "error" in broken and "no-such-kind" in broken["error"] and "\n" not in broken["error"]


def test_the_tables_show_every_row_and_say_what_failed() -> None:
    res = {
        "study": [
            {"args": [1, 2, "local"], "wall_s": 4.6, "main_mb": 272.0, "worker_mb": 275.0},
            {"args": [5, 1, "dask"], "error": "distributed is not installed"},
        ],
        "generation": [
            {"args": [50, 20, 16], "generation_s": 0.0086, "main_mb": 236.0},
            {"args": [50, 20, 256], "skipped": "a strategy holds at most 64 rules", "main_mb": 183.0},
        ],
        "physics": [{"args": [100], "batch_s": 0.01, "agent_steps_per_s": 172175.0, "main_mb": 229.0}],
    }
    text = scale.markdown(res)
    assert "| local | 1 | 2 | 4.6 | 272 | 275 |" in text
    assert "error: distributed is not installed" in text
    assert "| | 50 | 20 | 16 | 8.6 | 236 |" in text and "skipped: a strategy holds at most 64 rules" in text
    assert "| | 100 | 0.01 | 172,175 | 229 |" in text
