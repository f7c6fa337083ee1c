"""Regression tests of the reliability issue: each failure class a hostile user found, as a case
that failed before its fix (compare's tampered inputs, special files, bombs in a state file,
settings that crashed, verdicts from too little data)."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from anytime_learning.experiments.cli import main
from anytime_learning.experiments.config.schema import ConfigError
from tests.test_segments import summary

SRC = Path(__file__).resolve().parents[1]


def one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("anytime: error: ") and err.count("\n") == 0, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    return err


# ---------------------------------------------------------------- compare


def _study() -> dict:
    return json.loads(json.dumps(summary([[0.5] * 8] * 2, [[0.6] * 8] * 2)))  # a copy: SCHEDULE is shared


def _tampered(kind: str) -> object:
    r = _study()
    if kind == "empty blocks":
        r["blocks"] = []
    elif kind in ("block 0", "block 1.5", "block inf"):
        r["block"] = {"block 0": 0, "block 1.5": 1.5, "block inf": math.inf}[kind]
    elif kind == "missing condition":
        del r["blocks"][3]["anytime"]
    elif kind == "ragged runs":
        r["blocks"][5]["anytime"]["runs"] = [0.5]
    elif kind == "null schedule":
        r["schedule"] = None
    elif kind == "string schedule":
        r["schedule"] = "1-80"
    elif kind == "null conditions":
        r["conditions"] = None
    elif kind == "env a word":
        r["schedule"][1]["mean"] = "fast"
    elif kind == "nan score":
        r["blocks"][2]["anytime"]["runs"] = [math.nan, 0.5]
    elif kind == "inf score":
        r["blocks"][2]["anytime"]["runs"] = [math.inf, 0.5]
    elif kind == "score above 1":
        r["blocks"][2]["anytime"]["runs"] = [7.0, 0.5]
    elif kind == "segment gap":
        r["schedule"][1]["first"] = 50
    elif kind == "runs a dict":
        r["blocks"][0]["anytime"]["runs"] = {"a": 1}
    elif kind == "huge integer score":
        r["blocks"][2]["anytime"]["runs"] = [10**400, 0.5]
    elif kind == "huge integer mean":
        r["schedule"][0]["mean"] = 10**400
    elif kind == "deep":
        return "[" * 100_000 + "]" * 100_000
    return r


TAMPERED = ["empty blocks", "block 0", "block 1.5", "block inf", "missing condition", "ragged runs", "null schedule",
            "string schedule", "null conditions", "env a word", "nan score", "inf score", "score above 1",
            "segment gap", "runs a dict", "huge integer score", "huge integer mean", "deep"]  # fmt: skip


@pytest.mark.parametrize("kind", TAMPERED)
def test_a_tampered_results_json_is_one_line_in_compare(tmp_path, capsys, kind) -> None:
    (tmp_path / "a.json").write_text(json.dumps(_study()))
    r = _tampered(kind)
    text = r if isinstance(r, str) else json.dumps(r)  # json.dumps writes NaN and Infinity, as a tamperer would
    (tmp_path / "b.json").write_text(text)
    assert main(["compare", str(tmp_path / "b.json"), str(tmp_path / "b.json"), "--json"]) == 2  # not caught by a mismatch
    one_line_error(capsys, "b.json")


@pytest.mark.parametrize("tol", ["nan", "-5", "inf", "2"])
def test_compare_refuses_a_tolerance_that_is_not_a_block_score(tmp_path, capsys, tol) -> None:
    (tmp_path / "a.json").write_text(json.dumps(_study()))
    with pytest.raises(SystemExit) as e:
        main(["compare", str(tmp_path / "a.json"), str(tmp_path / "a.json"), "--tolerance", tol])
    assert e.value.code == 2
    assert "--tolerance" in capsys.readouterr().err


@pytest.mark.parametrize("score", [0.5, math.nan, math.inf])
def test_compare_json_is_strict_json_or_a_refusal(tmp_path, capsys, score) -> None:
    one = _study()
    one["blocks"][4]["anytime"]["runs"] = [score, 0.5]  # NaN in, NaN out, before: --json printed NaN
    (tmp_path / "a.json").write_text(json.dumps(one))
    rc = main(["compare", str(tmp_path / "a.json"), str(tmp_path / "a.json"), "--json"])
    out = capsys.readouterr()
    assert rc == (0 if score == 0.5 else 2), out.err
    if rc == 0:
        json.loads(out.out, parse_constant=lambda c: pytest.fail(f"{c} in --json output"))


def test_compare_out_follows_the_folder_rules(tmp_path, capsys) -> None:
    (tmp_path / "a.json").write_text(json.dumps(_study()))
    args = ["compare", str(tmp_path / "a.json"), str(tmp_path / "a.json")]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "compare.md").write_text("my notes")
    assert main([*args, "--out", str(mine)]) == 2
    one_line_error(capsys, "did not write")
    assert (mine / "compare.md").read_text() == "my notes"  # a user's file is never overwritten
    ours = tmp_path / "ours"
    assert main([*args, "--out", str(ours)]) == 0
    manifest = json.loads((ours / ".anytime-manifest.json").read_text())
    assert {"compare.md", "compare.json"} <= set(manifest)
    assert main([*args, "--out", str(ours)]) == 0  # its own files again: allowed
    assert main(["compare", str(ours / "compare.json"), str(ours / "compare.json")]) == 2  # not a study's results
    capsys.readouterr()
    study = tmp_path / "both" / "a"  # a comparison beside the studies it compares: their folders are ours too
    assert main(["run", "--quick", "--seeds", "1", "--no-record", "--out", str(study)]) == 0
    assert main(["compare", str(study), str(study), "--out", str(tmp_path / "both")]) == 0
    capsys.readouterr()
    (study / "user.txt").write_text("mine")
    assert main(["compare", str(study), str(study), "--out", str(tmp_path / "both")]) == 2
    one_line_error(capsys, "user.txt")


def test_an_out_folder_holds_one_command_with_its_settings(tmp_path, capsys) -> None:
    """A folder's results are replaced or mixed only by the same command with the same settings; another command or
    other settings need --force (a learn once overwrote a study's config.yaml beside the study's results)."""
    (tmp_path / "a.json").write_text(json.dumps(_study()))
    args = ["compare", str(tmp_path / "a.json"), str(tmp_path / "a.json")]
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 0
    before = (out / "compare.json").read_bytes()
    assert main([*args, "--tolerance", "0.1", "--out", str(out)]) == 2
    one_line_error(capsys, "`anytime compare` with tolerance 0.05, not 0.1", "--force")
    assert main(["learn", "--model", "plain", "--generations", "1", "--quiet", "--out", str(out)]) == 2
    one_line_error(capsys, "`anytime compare`, not `anytime learn`")
    assert (out / "compare.json").read_bytes() == before and not (out / "best.yaml").exists()
    assert main([*args, "--out", str(out)]) == 0  # the same command and settings again: its own results
    assert main([*args, "--tolerance", "0.1", "--out", str(out), "--force"]) == 0
    capsys.readouterr()
    assert json.loads((out / ".anytime-owner.json").read_text())["settings"]["tolerance"] == 0.1
    with pytest.raises(SystemExit) as e:  # argparse's own exit, with its one line
        main([*args, "--out", ""])
    assert e.value.code == 2 and "empty folder name" in capsys.readouterr().err


def test_the_owner_counts_files_by_content_places_by_place_and_is_left_by_a_killed_command(tmp_path, capsys, monkeypatch) -> None:
    from anytime_learning.experiments.runtime import files

    (tmp_path / "a.json").write_text(json.dumps(_study()))
    out = tmp_path / "o"
    assert main(["compare", str(tmp_path / "a.json"), str(tmp_path / "a.json"), "--out", str(out)]) == 0
    monkeypatch.chdir(tmp_path)  # the same study under another spelling: the same owner
    assert main(["compare", "./a.json", str(tmp_path / "o" / ".." / "a.json"), "--out", "o"]) == 0
    legacy = tmp_path / "legacy"  # results from before owners were recorded
    assert main(["compare", "a.json", "a.json", "--out", str(legacy)]) == 0
    (legacy / files.OWNER).unlink()
    assert main(["compare", "a.json", "a.json", "--out", str(legacy)]) == 2
    one_line_error(capsys, "not recorded", "--force")
    killed = tmp_path / "killed"  # the owner is on disk before the first result: as a killed command leaves it
    with files.claim(killed, owner={"command": "learn", "settings": {"seed": 0}}):
        files.write_text_atomic(killed / "state.npz", "x")
        assert json.loads((killed / files.OWNER).read_text())["settings"] == {"seed": 0}


def test_the_api_checks_its_arguments_and_its_out_folder(tmp_path) -> None:
    import anytime_learning as al

    with pytest.raises(TypeError, match="scenario: dict"):
        al.learn({})
    with pytest.raises(TypeError, match="generations: '2'"):
        al.learn("normal", generations="2")
    with pytest.raises(ValueError, match="threads: 0"):
        al.learn("normal", threads=0)
    with pytest.raises(TypeError, match="strategies"):
        al.evaluate(["default"], "normal")
    with pytest.raises(ValueError, match="episodes: 0"):
        al.evaluate(al.default_strategies(), "normal", episodes=0)
    with pytest.raises(ValueError, match="seeds: 0"):
        al.run_study("table1", tmp_path / "s", seeds=0)
    out = tmp_path / "l"
    al.learn("normal", generations=1, seed=0, model="plain", out=out, score_episodes=20)
    with pytest.raises(ConfigError, match="seed 0, not 5"):  # as the command claims it
        al.learn("normal", generations=1, seed=5, model="plain", out=out, score_episodes=20)


# ---------------------------------------------------------------- special files


def _cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "anytime_learning.experiments.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=SRC.parent)  # fmt: skip


@pytest.fixture()
def fifo(tmp_path) -> Path:
    f = tmp_path / "pipe.yaml"
    os.mkfifo(f)
    return f


@pytest.mark.parametrize("role", ["scenario", "strategy", "model", "results", "state"])
def test_a_fifo_is_refused_at_once_not_waited_on(tmp_path, fifo, role) -> None:
    if role == "state":
        out = tmp_path / "learn"
        out.mkdir()
        os.mkfifo(out / "state.npz")
        args = ["learn", "--generations", "1", "--model", "plain", "--out", str(out), "--resume", "--force"]
    else:
        args = {"scenario": ["evaluate", "--scenario", str(fifo)], "strategy": ["evaluate", "--strategy", str(fifo)],
                "model": ["diagnose", "normal", "--model", str(fifo)],
                "results": ["compare", str(fifo), str(fifo)]}[role]  # fmt: skip
    p = _cli(*args)  # a hang is a TimeoutExpired: the test fails
    assert p.returncode == 2, p.stderr
    assert "not a regular file" in p.stderr and "Traceback" not in p.stderr
    if role == "state":  # the lock was let go: the folder is usable again
        os.unlink(out / "state.npz")
        assert _cli(*args).returncode == 0


@pytest.mark.parametrize("dev", ["/dev/urandom", "/dev/zero"])
def test_devices_are_refused(capsys, dev) -> None:
    assert main(["evaluate", "--strategy", dev]) == 2
    one_line_error(capsys, "not a regular file")
    assert main(["evaluate", "--scenario", dev]) == 2
    one_line_error(capsys, "not a regular file")


def test_a_sparse_giant_results_json_is_refused_without_reading_it(tmp_path, capsys) -> None:
    f = tmp_path / "results.json"
    with open(f, "wb") as h:
        h.truncate(2 << 30)  # 2 GiB that take no disk
    import resource

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert main(["compare", str(f), str(f)]) == 2
    one_line_error(capsys, "larger than")
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 400_000  # KiB: it read at most the cap


def _state_with(tmp_path, name: str, member: bytes) -> Path:
    """A real state file (one generation of the plain model) with ``name`` replaced or added."""
    out = tmp_path / "learn"
    assert main(["learn", "--generations", "1", "--model", "plain", "--out", str(out)]) == 0
    f = out / "state.npz"
    with zipfile.ZipFile(f) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    members[name] = member
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for k, v in members.items():
            z.writestr(k, v)
    f.write_bytes(buf.getvalue())
    return out


def test_a_state_member_that_claims_93_gib_is_refused_before_allocation(tmp_path, capsys) -> None:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (12_500_000_000,)})
    out = _state_with(tmp_path, "fitness.npy", buf.getvalue())  # the header alone: it claims 93 GiB
    capsys.readouterr()
    assert main(["learn", "--generations", "2", "--model", "plain", "--out", str(out), "--resume"]) == 2
    one_line_error(capsys, "fitness", "MiB")


def test_a_state_with_a_foreign_member_is_refused(tmp_path, capsys) -> None:
    a = io.BytesIO()
    np.save(a, np.zeros(1000))
    out = _state_with(tmp_path, "extra.npy", a.getvalue())
    capsys.readouterr()
    assert main(["learn", "--generations", "2", "--model", "plain", "--out", str(out), "--resume"]) == 2
    one_line_error(capsys, "extra.npy", "not a member")


# ---------------------------------------------------------------- allowed settings that crashed


def _scenario(tmp_path: Path, name: str, text: str) -> Path:
    f = tmp_path / f"{name}.yaml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("steps", [pytest.param(1, marks=pytest.mark.slow), 3, pytest.param(7, marks=pytest.mark.slow)])
def test_short_episodes_diagnose_and_learn(tmp_path, capsys, steps) -> None:
    f = _scenario(tmp_path, "short", f"extends: normal\nname: short\nworld:\n  task:\n    steps: {steps}\n")
    mode = []
    if steps == 1:  # two poses per episode: a record holds no velocity to start the model from
        assert main(["diagnose", str(f), "--episodes", "24", "--out", str(tmp_path / "o")]) == 2
        one_line_error(capsys, "world.task.steps", "at least 2 steps")
        assert not (tmp_path / "o" / "diagnosis.json").exists()
        mode = ["--privileged"]
    assert main(["diagnose", str(f), "--episodes", "24", "--out", str(tmp_path / "d"), *mode]) == 0
    v = json.loads((tmp_path / "d" / "diagnosis.json").read_text())["verdict"]
    assert math.isfinite(v["one_step_rms_before"])
    assert main(["learn", "--scenario", str(f), "--generations", "1", "--out", str(tmp_path / "l")]) == 0
    capsys.readouterr()


def test_a_model_delay_longer_than_the_episode_runs(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "d", "extends: normal\nname: d\nworld:\n  task:\n    steps: 8\n  model:\n"
                                 "    extensions:\n      actuation_delay: {steps: 10}\n")  # fmt: skip
    assert main(["evaluate", "--scenario", str(f), "--world", "model", "--episodes", "20", "--json"]) == 0
    assert 0 <= json.loads(capsys.readouterr().out)["mean_payoff"] <= 1
    m = tmp_path / "m.yaml"
    m.write_text("extensions:\n  actuation_delay: {steps: 10}\n")
    assert main(["diagnose", str(f), "--episodes", "24", "--model", str(m)]) == 0
    assert main(["learn", "--scenario", str(f), "--generations", "1"]) == 0  # calibrates the scenario's model


def test_the_model_monitor_runs_on_short_episodes(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "t5", "extends: table1\nname: t5\nworld:\n  task:\n    steps: 5\n")
    args = ["run", str(f), "--quick", "--no-record", "--seeds", "1", "--conditions", "anytime_model"]
    assert main([*args, "--out", str(tmp_path / "o")]) == 0
    r = json.loads((tmp_path / "o" / "results.json").read_text())
    assert all(0 <= b["anytime_model"]["mean"] <= 1 for b in r["blocks"])


def test_elitism_that_fills_the_population_is_refused_at_load(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "e", "extends: normal\nname: e\nlearning:\n  population: 5\n  elitism: 5\n")
    assert main(["learn", "--scenario", str(f), "--generations", "1"]) == 2
    one_line_error(capsys, "learning.elitism", "learning.population")
    from anytime_learning.learning.selection import sus

    assert sus(np.random.default_rng(0), np.zeros(4), 0).tolist() == []  # nothing to draw, nothing divided by


def test_quick_on_a_schedule_too_short_for_it_is_refused(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "s", "extends: table1\nname: s\nanytime:\n  episodes: 14\n  block: 2\n  schedule:\n"
                                 "    - {first: 1, last: 10, mean: 250.0, sd: 33.3}\n"
                                 "    - {first: 11, last: 14, mean: 400.0, sd: 10.0}\n")  # fmt: skip
    out = tmp_path / "o"
    assert main(["run", str(f), "--quick", "--out", str(out)]) == 2
    one_line_error(capsys, "--quick", "schedule[1]")
    assert not (out / "results.json").exists() and not (out / "config.yaml").exists()


def test_a_learner_that_cannot_fit_in_memory_is_refused_before_it_allocates(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "b", "extends: table1\nname: b\nlearning:\n  population: 10000\n  episodes: 100000\n")
    assert main(["learn", "--scenario", str(f), "--generations", "1", "--model", "plain"]) == 2
    one_line_error(capsys, "learning.population x learning.episodes", "GiB")
    assert main(["run", str(f), "--quick", "--out", str(tmp_path / "o")]) == 2
    one_line_error(capsys, "learning.population x learning.episodes")


# ---------------------------------------------------------------- verdicts from too little data


def test_a_diagnosis_from_too_few_episodes_says_so(tmp_path, capsys) -> None:
    for n in (8, 10, 12):
        assert main(["diagnose", "normal", "--episodes", str(n), "--out", str(tmp_path / str(n))]) == 0
        line = capsys.readouterr().out
        # what a deployment records (the default) can show the boat's gap is there, but not name it
        assert (
            "too few episodes to decide" in line or "too few episodes to identify it" in line
        ) and "no significant gap" not in line
        v = json.loads((tmp_path / str(n) / "diagnosis.json").read_text())["verdict"]
        assert v["decidable"] is False and v["explained"] is False
    assert main(["diagnose", "normal", "--episodes", "40"]) == 0
    assert "too few episodes" not in capsys.readouterr().out


def test_decidability_follows_the_signed_rank_tests_resolution() -> None:
    from anytime_learning.monitor.diagnosis import decidability
    from anytime_learning.monitor.gap import paired_p

    for cands, alpha in ((1, 0.05), (11, 0.01), (15, 0.05)):
        need = decidability(100, cands, alpha)["heldout_needed"]
        best = [paired_p(np.arange(1.0, n + 1), np.zeros(n)) * cands for n in (need - 1, need)]  # all improve
        assert best[1] < alpha <= best[0]


# ---------------------------------------------------------------- processes and folders


def test_a_cached_run_with_malformed_restarts_is_recomputed() -> None:
    from anytime_learning.experiments.studies.lesion import cached_run

    good = {"config_hash": "h", "blocks": [0.5, 0.6], "condition": "anytime", "seed": 0, "wall_s": 1.0,
            "restarts": [{"episode": 3}], "adoptions": []}  # fmt: skip
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "r.json"
        for restarts in ([{"episode": 3}], [{"episode": "x"}], [3], [{"mean": 1}], [{"episode": True}]):
            f.write_text(json.dumps({**good, "restarts": restarts}))
            r, why = cached_run(f, "h", "anytime", 0, 2)
            assert (r is not None) == (restarts == [{"episode": 3}]), (restarts, why)
        f.write_text(json.dumps({**good, "wall_s": 10**400}))
        assert cached_run(f, "h", "anytime", 0, 2)[0] is None


def test_a_scheduler_that_is_not_an_address_is_one_line(tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    argv = ["run", "--quick", "--executor", "dask", "--scheduler", "notaurl", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    one_line_error(capsys, "--scheduler", "tcp://")


def test_a_finished_dask_study_runs_again_in_its_folder(tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    argv = ["run", "--quick", "--seeds", "1", "--no-record", "--executor", "dask", "--out", str(tmp_path / "o")]
    assert main(argv) == 0
    assert not list((tmp_path / "o").rglob("dask-scratch-space"))  # Dask's scratch lives outside --out
    capsys.readouterr()
    assert main(argv) == 0
    assert "2 done before, 0 to run" in capsys.readouterr().err


def _full_disk(limit: int):
    """A child's view of a disk with ``limit`` bytes left for any one file (writes past it fail with EFBIG)."""
    import resource
    import signal

    def pre() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


@pytest.mark.parametrize("what", ["evaluate", "learn", "run"])
def test_a_full_disk_is_one_line_and_leaves_no_temporary(tmp_path, what) -> None:
    out = tmp_path / "o"
    args = {"evaluate": ["evaluate", "--record", str(tmp_path / "e.rrd"), "--episodes", "100"],
            "learn": ["learn", "--generations", "2", "--model", "plain", "--out", str(out)],
            "run": ["run", "--quick", "--seeds", "1", "--out", str(out)]}[what]  # fmt: skip
    p = subprocess.run([sys.executable, "-m", "anytime_learning.experiments.cli", *args], capture_output=True,
                       text=True, timeout=300, preexec_fn=_full_disk(20_000 if what == "learn" else 100_000))  # fmt: skip
    assert p.returncode == 2, p.stderr
    err = p.stderr.strip().splitlines()[-1]
    assert err.startswith("anytime: error: ") and "Traceback" not in p.stderr and "ERROR" not in p.stderr, p.stderr
    assert "nothing was left behind" in err
    assert not [f for f in tmp_path.rglob("*") if f.name.endswith(".tmp")]
    assert not (out / "results.json").exists()


def test_record_onto_a_folder_or_a_users_file_is_refused_before_anything_is_written(tmp_path, capsys) -> None:
    (tmp_path / "rec").mkdir()
    (tmp_path / "notes.txt").write_text("mine")
    os.mkfifo(tmp_path / "pipe")
    for name in ("rec", "notes.txt", "pipe"):
        assert main(["evaluate", "--record", str(tmp_path / name), "--episodes", "5"]) == 2
        one_line_error(capsys, name)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["notes.txt", "pipe", "rec"]
    assert (tmp_path / "notes.txt").read_text() == "mine" and not list((tmp_path / "rec").iterdir())
    assert main(["evaluate", "--record", str(tmp_path / "r.rrd"), "--episodes", "2"]) == 0
    assert main(["evaluate", "--record", str(tmp_path / "r.rrd"), "--episodes", "2"]) == 0  # a recording: replaced
    capsys.readouterr()


def test_a_model_monitor_too_small_for_its_tests_is_refused(tmp_path, capsys) -> None:
    f = _scenario(tmp_path, "m", "extends: table1\nname: m\nmonitor:\n  model:\n    min_episodes: 10\n")
    assert main(["run", str(f), "--conditions", "anytime_model", "--out", str(tmp_path / "o")]) == 2
    one_line_error(capsys, "monitor.model.min_episodes", "22 or more")
    assert main(["evaluate", "--scenario", str(f), "--episodes", "2"]) == 0  # no model monitor there: allowed
