"""Hostile input, tampered state and shared folders: never a crash, never a traceback, nothing lost.
One test per class of the review that found them; the crash-prone ones run in a subprocess, so a
regression fails the test instead of killing the suite."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from anytime_learning.agents.rules import StrategyError, from_dict
from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.config.schema import ConfigError, parse_yaml

EXE = os.path.join(os.path.dirname(sys.executable), "anytime")
HERE = Path(__file__).parent


def anytime(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd)


class Ran:
    """What an in-process call of the command returned (the shape of ``subprocess.CompletedProcess``)."""

    def __init__(self, returncode: int, stdout: str, stderr: str) -> None:
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def cli(*args: object) -> Ran:
    """The command run in this process: for inputs that cannot crash the interpreter (fast)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as e:  # argparse
            rc = int(e.code or 0)
    return Ran(rc, out.getvalue(), err.getvalue())


def refused(r: subprocess.CompletedProcess | Ran, *words: str) -> None:
    """Exit 2 with one line on stderr, no traceback, naming what is wrong."""
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr[-500:]
    for w in words:
        assert w in r.stderr, (w, r.stderr)


def scenario(tmp: Path, text: str, name: str = "s.yaml") -> Path:
    f = tmp / name
    f.write_text(text) if isinstance(text, str) else f.write_bytes(text)
    return f


@pytest.fixture(scope="module")
def learned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("learned") / "run"
    r = anytime("learn", "--generations", "6", "--out", out, "--quiet", "--model", "plain")
    assert r.returncode == 0, r.stderr
    return out


# ---------------------------------------------------------------- memory corruption and native aborts


def test_a_state_shifted_out_of_range_is_refused_not_run(learned, tmp_path) -> None:
    z = dict(np.load(learned / "state.npz"))
    for key, delta in (("pop_turn", 100), ("pop_lo", -50), ("pop_counts", 1000)):
        out = tmp_path / key
        out.mkdir()
        bad = dict(z)
        bad[key] = bad[key] + delta
        np.savez(out / "state.npz", **bad)
        (out / ".anytime-manifest.json").write_text('["state.npz"]')  # as if we had written it
        (out / ".anytime-owner.json").write_bytes((learned / ".anytime-owner.json").read_bytes())
        refused(anytime("learn", "--generations", "8", "--out", out, "--resume", "--quiet", "--model", "plain"),
                "state.npz", key.split("_")[0])  # fmt: skip
    for key in ("fitness", "case_scores"):  # optional arrays of the wrong kind
        out = tmp_path / f"{key}-text"
        out.mkdir()
        np.savez(out / "state.npz", **{**z, key: np.array(["abc"] * 50)})
        (out / ".anytime-manifest.json").write_text('["state.npz"]')
        (out / ".anytime-owner.json").write_bytes((learned / ".anytime-owner.json").read_bytes())
        refused(cli("learn", "--generations", "8", "--out", out, "--resume", "--quiet", "--model", "plain"), "state.npz", key)


@pytest.mark.parametrize("text,key", [
    ("world:\n  physics:\n    boat:\n      tracker: {mass: .inf}\n", "world.physics.boat.tracker.mass"),
    ("world:\n  physics:\n    ideal:\n      target: {moment: .inf}\n", "world.physics.ideal.target.moment"),
    ("world:\n  physics:\n    effects: {current: {velocity: [.inf, 0]}}\n", "world.physics.effects.current.velocity[0]"),
    ("world:\n  task: {placement_max: 1.0e+300}\n", "world.task.placement_max"),
    ("world:\n  physics:\n    boat:\n      tracker: {max_thrust: .nan}\n", "world.physics.boat.tracker.max_thrust"),
])  # fmt: skip
def test_infinite_or_absurd_physics_is_refused_before_chipmunk(tmp_path, text, key) -> None:
    refused(anytime("evaluate", "--scenario", scenario(tmp_path, "extends: normal\n" + text), "--episodes", "4"), key)


# ---------------------------------------------------------------- YAML bombs


BOMB = "".join(f"{k}: &{k} [{', '.join([f'*{p}'] * 9)}]\n" for p, k in zip("abcde", "bcdef", strict=True))
BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + BOMB  # nine to the sixth: about half a million strings


def test_alias_bombs_are_refused_at_once(tmp_path) -> None:
    t0 = time.perf_counter()
    r = cli("evaluate", "--scenario", scenario(tmp_path, "extends: normal\n" + BOMB), "--episodes", "4")
    refused(r, "aliases")
    s = tmp_path / "strategy.yaml"
    s.write_text(BOMB + "name: *f\nrules: [{then: {turn: 0, speed: 0}}]\n")
    r2 = cli("evaluate", "--strategy", s, "--episodes", "4")
    refused(r2, "aliases")
    assert len(r.stderr) + len(r2.stderr) < 1000 and time.perf_counter() - t0 < 30


# ---------------------------------------------------------------- one line, never a traceback


@pytest.mark.parametrize("raw,words", [
    (b"extends: normal\nname: \xff\xfe\n", ("not UTF-8",)),
    ("extends: normal\nworld: " + "{a: " * 200 + "1" + "}" * 200 + "\n", ("nested",)),
    ("extends: normal\nworld:\n  task: {detection_radius: 0}\n", ("world.task.detection_radius", "allowed")),
    ("", ("empty scenario",)),
    ("extends: normal\nworld:\n  task: {detection_radius: 1" + "0" * 5000 + "}\n", ("line 3", "5001 digits")),
    ("extends: normal\nworld:\n  task: {detection_radius: 1" + "0" * 39 + "}\n", ("world.task.detection_radius",)),
    ('extends: normal\n"\\n": 0\n', ("\\n: unknown key", "allowed")),
    ('extends: normal\nworld: {"a\\u2028b\\x00": 1}\n', ("world.a\\u2028b\\x00", "unknown key")),
    ('extends: "\\0"\n', ("extends", "not a usable path", "allowed")),
    ("extends: " + "a" * 5000 + "\n", ("extends", "not a usable path")),
])  # fmt: skip
def test_bad_files_are_one_line(tmp_path, raw, words) -> None:
    refused(cli("evaluate", "--scenario", scenario(tmp_path, raw), "--episodes", "4"), *words)


def test_paths_the_os_refuses_are_one_line() -> None:
    refused(cli("evaluate", "--scenario", "a" * 5000, "--episodes", "4"), "File name too long")
    refused(cli("learn", "--generations", "1", "--out", "b" * 5000), "File name too long")


def test_bad_numbers_on_the_command_line_are_one_line(tmp_path) -> None:
    refused(cli("evaluate", "--episodes", "100000000"), "--episodes", "10,000,000")
    refused(cli("evaluate", "--episodes", "ten"), "--episodes", "not a whole number")
    refused(cli("diagnose", "normal", "--episodes", "1"), "--episodes")
    f = tmp_path / "afile"
    f.write_text("mine")
    refused(cli("learn", "--generations", "2", "--out", f), "is a file")
    assert f.read_text() == "mine"


@pytest.mark.parametrize("bound", [float("inf"), -(2**63) - 1, 10**400])
def test_a_strategy_interval_with_infinity_or_a_huge_integer_is_one_line(bound) -> None:
    with pytest.raises(StrategyError, match=r"rules\[0\]\.if\.range"):
        from_dict({"rules": [{"if": {"range": [0, bound]}, "then": {"turn": 0, "speed": 300}}]}, "s.yaml")
    with pytest.raises(StrategyError, match=r"rules\[0\]\.if\.range"):
        from_dict({"rules": [{"if": {"range": [bound, 1000]}, "then": {"turn": 0, "speed": 300}}]}, "s.yaml")


def test_truncated_flipped_and_foreign_states_are_one_line(learned, tmp_path) -> None:
    raw = (learned / "state.npz").read_bytes()
    for name, data in (("truncated", raw[: len(raw) // 2]), ("flipped", raw[:100] + bytes([raw[100] ^ 0xFF]) + raw[101:]),
                       ("header", b"PK\x03\x04" + b"\0" * 60)):  # fmt: skip
        out = tmp_path / name
        out.mkdir()
        (out / "state.npz").write_bytes(data)
        (out / ".anytime-manifest.json").write_text('["state.npz"]')
        (out / ".anytime-owner.json").write_bytes((learned / ".anytime-owner.json").read_bytes())
        refused(cli("learn", "--generations", "8", "--out", out, "--resume", "--quiet", "--model", "plain"), "state.npz")


def test_the_diagnosis_runs_on_a_model_at_the_bounds_of_its_extensions(tmp_path, capsys) -> None:
    m = tmp_path / "m.yaml"
    m.write_text("extensions:\n  turn_rate_limit: {tracker_deg: 1.0, target_deg: 180.0}\n"
                 "  speed_lag: {tracker: 20.0, target: 0.0}\n  lateral_slip: {slip: 0.99}\n  drag: {coefficient: 0.9}\n"
                 "  actuation_delay: {steps: 10}\nsubsteps: 1\n")  # fmt: skip
    assert main(["diagnose", "normal", "--episodes", "24", "--model", str(m), "--json"]) == 0
    v = json.loads(capsys.readouterr().out)["verdict"]
    assert np.isfinite(v["one_step_rms_after"]) and v["significant_gap"]


# ---------------------------------------------------------------- silent misreadings


def test_duplicate_keys_whole_circles_and_false_speeds_are_not_misread() -> None:
    with pytest.raises(ConfigError, match="duplicate key"):
        parse_yaml("seed: 1\nseed: 2\n", "s.yaml")
    st = from_dict({"rules": [{"if": {"bearing": [0, 360]}, "then": {"turn": 0, "speed": 300}}]})
    assert (st.lo[0, 2], st.hi[0, 2]) == (0, 7)  # every bearing, not "ahead only"
    with pytest.raises(StrategyError, match="then.speed"):
        from_dict({"rules": [{"then": {"turn": 0, "speed": False}}]})
    with pytest.raises(StrategyError, match="then.turn"):
        from_dict({"rules": [{"then": {"turn": True, "speed": 0}}]})


def test_json_output_is_strict(capsys) -> None:
    assert main(["diagnose", "normal", "--episodes", "16", "--json"]) == 0
    json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))


# ---------------------------------------------------------------- resume and reuse trust nothing


def test_resume_refuses_another_seed_scenario_or_population(learned, tmp_path) -> None:
    for extra, text in ((["--seed", "7"], None), ([], "extends: normal\nlearning: {population: 20}\n"),
                        ([], "extends: normal\nworld: {target: {mean: 300.0}}\n")):  # fmt: skip
        out = tmp_path / f"r{len(list(tmp_path.iterdir()))}"
        out.mkdir()
        (out / "state.npz").write_bytes((learned / "state.npz").read_bytes())
        (out / ".anytime-manifest.json").write_text('["state.npz"]')
        # --force past the folder's owner check (it would refuse first, when the owner is recorded): the state's own
        # fingerprint refuses it too
        args = ["learn", "--generations", "8", "--out", out, "--resume", "--quiet", "--model", "plain", "--force", *extra]
        if text:
            args += ["--scenario", scenario(tmp_path, text, f"{out.name}.yaml")]
        refused(cli(*args), "meta.tag")


def test_resume_refuses_nonsense_headers(learned, tmp_path) -> None:
    z = dict(np.load(learned / "state.npz"))
    for field, value in (("target", [float("nan"), 33.3]), ("generation", 10**9), ("epoch", -1), ("rng", "x")):
        meta = json.loads(str(z["meta"]))
        meta[field] = value
        out = tmp_path / field
        out.mkdir()
        np.savez(out / "state.npz", **{**z, "meta": np.array(json.dumps(meta))})
        (out / ".anytime-manifest.json").write_text('["state.npz"]')
        (out / ".anytime-owner.json").write_bytes((learned / ".anytime-owner.json").read_bytes())
        refused(cli("learn", "--generations", "8", "--out", out, "--resume", "--quiet", "--model", "plain"), "meta.")


def test_edited_run_results_are_recomputed_not_reused(tmp_path) -> None:
    out = tmp_path / "study"
    args = ["run", "--quick", "--out", out, "--no-record", "--seeds", "1", "--conditions", "baseline", "--workers", "1"]
    assert cli(*args).returncode == 0
    f = out / "runs" / "baseline-seed0.json"
    good = json.loads(f.read_text())
    for bad in ({**good, "blocks": good["blocks"][:3]}, {**good, "blocks": ["x"] * len(good["blocks"])}):
        f.write_text(json.dumps(bad))
        r = cli(*args)
        assert r.returncode == 0 and "running it again" in r.stderr and "0 done before, 1 to run" in r.stderr
        res = json.loads((out / "results.json").read_text())
        assert [b["baseline"]["runs"][0] for b in res["blocks"]] == good["blocks"]
    f.write_text('{"blocks": [NaN]')
    assert "not readable JSON" in cli(*args).stderr


# ---------------------------------------------------------------- shared folders and resources


def test_a_second_process_on_the_same_out_stops_naming_the_holder(tmp_path) -> None:
    out = tmp_path / "shared"
    first = subprocess.Popen([EXE, "run", "--quick", "--out", str(out), "--no-record"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.time() + 60
    while not (out / ".anytime.lock").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    second = cli("run", "--quick", "--out", out, "--no-record")
    first.communicate(timeout=600)
    assert first.returncode == 0
    refused(second, "in use by another anytime process", f"pid {first.pid}")
    assert json.loads((out / "results.json").read_text())["blocks"]


def test_a_refused_command_leaves_no_folder_it_made_and_keeps_the_users(tmp_path) -> None:
    """A bad --model is found after --out is claimed: the folder the command made goes again, lock and all; a
    folder the user made stays, with nothing of the run in it but the lock."""
    new, mine = tmp_path / "new" / "run", tmp_path / "mine"
    mine.mkdir()
    for out in (new, mine):
        refused(cli("learn", "--generations", "2", "--out", out, "--model", str(tmp_path / "no.yaml")), "no.yaml")
        refused(cli("learn", "--generations", "2", "--out", out, "--model", "physics"), "--model physics", "calibrate")
    assert not new.exists() and new.parent.is_dir()
    assert [p.name for p in mine.iterdir()] == [".anytime.lock"]


def test_a_second_learner_study_on_the_same_out_stops_while_the_first_runs(tmp_path) -> None:
    """``study-learning`` holds its --out for the whole study, not only while it writes: the second one stops at once
    and the first one's results are what the folder holds."""
    out = tmp_path / "study"
    first = subprocess.Popen([EXE, "study-learning", "curve", "--seeds", "1", "--generations", "400", "--workers", "1",
                              "--model", "plain", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)  # fmt: skip
    deadline = time.time() + 60
    while not (out / ".anytime.lock").exists() and time.time() < deadline:
        time.sleep(0.05)
    second = cli("study-learning", "curve", "--seeds", "1", "--generations", "2", "--model", "plain", "--out", out)
    first.communicate(timeout=600)
    assert first.returncode == 0
    refused(second, "in use by another anytime process", f"pid {first.pid}")
    assert list(json.loads((out / "curve.json").read_text())["model_score"]) == ["400"]


def test_a_folder_with_a_users_files_is_refused_unless_forced(tmp_path) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "best.yaml").write_text("my notes\n")
    refused(cli("learn", "--generations", "3", "--out", out, "--quiet", "--model", "plain"), "best.yaml", "--force")
    assert (out / "best.yaml").read_text() == "my notes\n"
    assert cli("learn", "--generations", "3", "--out", out, "--quiet", "--model", "plain", "--force").returncode == 0
    # once ours, the folder can be used again without --force
    assert cli("learn", "--generations", "4", "--out", out, "--quiet", "--model", "plain", "--resume").returncode == 0


def test_a_planted_link_at_a_temporary_name_is_never_followed(tmp_path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    for name in (".learn.rrd.tmp", ".state.npz.tmp", ".best.yaml.tmp"):
        (out / name).symlink_to(victim)
    assert cli("learn", "--generations", "3", "--out", out, "--quiet", "--model", "plain").returncode == 0
    assert victim.read_text() == "keep me" and (out / "learn.rrd").stat().st_size > 0


def test_workers_are_capped_at_jobs_and_cores(tmp_path) -> None:
    r = cli("run", "--quick", "--out", tmp_path / "w", "--no-record", "--seeds", "1", "--workers", "40")
    assert r.returncode == 0
    used = int(r.stderr.split("workers)")[0].rsplit("(local, ", 1)[1])
    assert used <= min(2, os.cpu_count() or 1)


# ---------------------------------------------------------------- fuzzing


def _fuzz(examples: int, seed: int) -> dict:
    r = subprocess.run([sys.executable, str(HERE / "hostile_fuzz.py"), str(examples), str(seed)], capture_output=True,
                       text=True, timeout=7200)  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_fuzzed_files_give_one_line_errors_or_finite_runs() -> None:
    res = _fuzz(60, 1)
    assert res["examples"] >= 60 and res["error"] > 0 and res["ran"] > 0


@pytest.mark.slow
def test_fuzz_5000_examples() -> None:
    res = _fuzz(5000, 2)
    assert res["examples"] >= 5000, res
    print(res)


# ---------------------------------------------------------------- a second hostile pass


def test_a_block_that_would_cross_a_change_is_refused(tmp_path) -> None:
    text = ("extends: table1\nanytime: {episodes: 20, block: 7, seeds: 1, schedule: [{first: 1, last: 10, mean: 250.0, "
            "sd: 33.3}, {first: 11, last: 20, mean: 400.0, sd: 10.0}]}\n")  # fmt: skip
    refused(cli("run", scenario(tmp_path, text), "--out", tmp_path / "o"), "anytime.block: 7 does not divide schedule[0]")
    assert not (tmp_path / "o").exists()
    refused(cli("run", scenario(tmp_path, "extends: table1\nanytime: {conditions: []}\n"), "--out", tmp_path / "o"),
            "anytime.conditions: []")  # fmt: skip


def test_quick_moves_a_schedules_changes_to_whole_blocks() -> None:
    from anytime_learning.experiments.config.scenario import load
    from anytime_learning.experiments.studies.lesion import quick

    for name in ("table1", "recurring", "effects", "turns"):
        ac = quick(load(name)).anytime
        assert ac.check() is None and ac.episodes == ac.schedule[-1].last
        assert all((s.last - s.first + 1) % ac.block == 0 for s in ac.schedule), name
    assert [s.last for s in quick(load("table1")).anytime.schedule] == [10, 50, 90, 130, 140]  # a fifth, as before


def test_numbers_in_exponent_form_are_numbers(tmp_path) -> None:
    assert parse_yaml("a: 2.2e5\nb: 1e6\nc: -3E-2\nd: 1.5e3\ne: 2.5e+2\nf: x1e5\ng: 7\n") == {
        "a": 220000.0, "b": 1e6, "c": -0.03, "d": 1500.0, "e": 250.0, "f": "x1e5", "g": 7}  # fmt: skip
    refused(cli("evaluate", "--scenario", scenario(tmp_path, "extends: normal\nworld: {physics: {substeps: 1e400}}\n"),
                "--episodes", 5), "world.physics.substeps")  # fmt: skip


def test_lists_on_the_command_line_name_each_entry_once(tmp_path) -> None:
    refused(cli("diagnose", "normal", "--candidates", "drag,drag", "--episodes", 8), "'drag' is listed twice")
    refused(cli("study-diagnosis", "--matrices", "blind,blind", "--out", tmp_path / "m"), "at most once")
    refused(cli("run", "--conditions", "", "--quick", "--out", tmp_path / "r"), "--conditions: ''")
    refused(cli("evaluate", "--record-episodes", 3, "--episodes", 5), "--record-episodes", "--record")
    refused(cli("learn", "--model", "calibrat", "--generations", 1), "--model: 'calibrat'", "calibrate, plain")
    refused(cli("evaluate", "--strategy", "bogus", "--episodes", 5), "--strategy: 'bogus'", "default:NAME")


def test_resume_to_fewer_generations_than_the_state_has_is_refused(learned, tmp_path) -> None:
    import shutil

    out = tmp_path / "again"
    shutil.copytree(learned, out)
    before = (out / "best.yaml").read_bytes()
    refused(cli("learn", "--generations", 3, "--resume", "--out", out, "--quiet", "--model", "plain"),
            "--generations: 3", "generation 6")  # fmt: skip
    assert (out / "best.yaml").read_bytes() == before


def test_an_interrupted_study_says_so_in_one_line(tmp_path) -> None:
    out = tmp_path / "cut"
    run = subprocess.Popen([EXE, "run", "--seeds", "1", "--no-record", "--out", str(out)],  # 10 s or more
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    deadline = time.time() + 60
    while not (out / "config.yaml").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    os.killpg(run.pid, 2)  # Ctrl-C: SIGINT to the whole process group, the workers included
    _, err = run.communicate(timeout=120)
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "anytime: interrupted", err[-800:]
    assert not (out / "results.json").exists()


def test_a_third_pass_refusals_name_the_flag_or_file(tmp_path) -> None:
    spin = tmp_path / "spin.yaml"
    spin.write_text("name: spin\nrules:\n  - {if: {}, then: {turn: 90, speed: 150}}\n")
    refused(cli("diagnose", "normal", "--episodes", 8, "--strategy", spin), "episodes: 8 for 9 strategies")
    refused(cli("diagnose", "normal", "--candidates", ""), "--candidates: empty")
    refused(cli("study-learning", "ablation", "--generations", "2,3"), "ablation learns for one number")
    refused(cli("study-learning", "curve", "--generations", "3,1"), "increasing order")
    refused(cli("bench", "--streams", 3), "--streams: only with --monitor")
    refused(cli("bench", "--scale", "--monitor"), "--scale and --monitor")
    refused(cli("screenshot", tmp_path / "none.rrd", tmp_path / "o.png"), "none.rrd: cannot read")
    refused(cli("screenshot", tmp_path / "none.rrd", tmp_path / "o.png", "--settle", "nan"), "--settle")
    refused(cli("study-diagnosis", "--dropout", 0.95, "--out", tmp_path / "d"), "--dropout: 0.95")
    short = scenario(tmp_path, "extends: normal\nworld: {task: {steps: 1}}\n", "short.yaml")
    refused(cli("diagnose", short, "--episodes", 8), f"{short}: world.task.steps")
