"""The lesion study at --quick size: outputs, recordings, restart-safety, and the Dask executor."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun as rr

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies.lesion import quick, run_study

KEYS = ("blocks", "restarts", "adoptions")


def comparable(res: dict) -> dict:
    return {k: res[k] for k in KEYS}


def anytime(*args: str, env: dict | None = None) -> subprocess.Popen:
    exe = os.path.join(os.path.dirname(sys.executable), "anytime")
    return subprocess.Popen([exe, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=env)  # fmt: skip


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("study") / "full"
    p = anytime("run", "--quick", "--out", str(out))
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    return out, json.loads((out / "results.json").read_text())


def test_quick_study_writes_every_output(uninterrupted) -> None:
    out, res = uninterrupted
    for f in ("results.json", "blocks.csv", "figure4.png", "config.yaml"):
        assert (out / f).stat().st_size > 0, f
    b = res["blocks"][3]
    assert set(b) >= {"block", "first_episode", "last_episode", "env", "anytime", "baseline", "p_value"}
    assert len(b["anytime"]["runs"]) == 2 and b["env"] == {"mean": 400.0, "sd": 10.0}
    assert res["wall_s"] > 0 and set(res["restarts"]) == {"anytime-seed0", "anytime-seed1", "baseline-seed0", "baseline-seed1"}
    assert all(not r for k, r in res["restarts"].items() if k.startswith("baseline"))
    changes = [s.first for s in quick(load("table1")).anytime.schedule[1:]]
    for seed in (0, 1):  # every run notices every change within 15 executed episodes
        eps = [e["episode"] for e in res["restarts"][f"anytime-seed{seed}"]]
        assert all(any(c <= e <= c + 15 for e in eps) for c in changes), (seed, eps)
    assert len((out / "blocks.csv").read_text().splitlines()) == len(res["blocks"]) + 1


def test_each_run_has_a_recording_with_its_content(uninterrupted, tmp_path) -> None:
    out, res = uninterrupted
    f = out / "runs" / "anytime-seed0.rrd"
    rows: dict[str, int] = {}
    text: list[str] = []
    for chunk in rr.chunk.RrdReader(str(f)).stream().collect().stream():
        e = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        if not chunk.is_static:  # a series' style is logged once, statically
            rows[e] = rows.get(e, 0) + batch.num_rows
        if e == "/events":
            col = batch.column(batch.schema.names.index("TextLog:text"))
            text += [str(v[0]) for v in col.to_pylist()]
    episodes = load("table1").anytime.episodes // 5
    assert rows["/world/tracker"] == episodes * 21 and rows["/world/target_path"] == episodes
    for e in ("/execution/payoff/payoff", "/execution/strategy/id", "/monitor/p/p_mean", "/monitor/p/alpha",
              "/monitor/speed/model_mean", "/monitor/speed/world_mean", "/monitor/spread/model_sd"):  # fmt: skip
        assert rows[e] == episodes, e
    assert rows["/blocks/score"] == len(res["blocks"])
    assert rows["/monitor/p/restart"] == len(res["restarts"]["anytime-seed0"])
    assert rows["/execution/payoff/adoption"] == len(res["adoptions"]["anytime-seed0"])
    # the learner's curves on both timelines: one generation per executed episode
    assert rows["/learning/score/best"] == 2 * episodes
    # the paper's condition fits no model, and the boat has no lag or clamp of the catalogue's form to set against one
    assert not any(e.startswith("/effects/") for e in rows), sorted(rows)
    assert sum("restart" in t for t in text) == len(res["restarts"]["anytime-seed0"])
    assert sum("adopted" in t for t in text) == len(res["adoptions"]["anytime-seed0"])
    env = {**os.environ, "HOME": str(tmp_path)}
    exe = os.path.join(os.path.dirname(sys.executable), "rerun")
    exe = exe if os.path.exists(exe) else shutil.which("rerun")  # rerun-sdk installed outside this environment
    r = subprocess.run([exe, "rrd", "verify", str(f)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr


def test_killed_study_resumes_to_identical_results(uninterrupted, tmp_path) -> None:
    _, want = uninterrupted
    _kill_and_resume(tmp_path / "killed", want, [])


def test_killed_study_with_the_model_monitor_resumes_to_identical_results(tmp_path) -> None:
    args = ["--conditions", "anytime_model,baseline", "--no-record"]
    full = tmp_path / "full"
    p = anytime("run", "--quick", "--out", str(full), *args)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    want = json.loads((full / "results.json").read_text())
    assert any(want["model_fits"][f"anytime_model-seed{s}"] for s in (0, 1))
    _kill_and_resume(tmp_path / "killed", want, args, keys=(*KEYS, "model_fits", "disagreements"))


@pytest.mark.parametrize("sig", [signal.SIGKILL, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_killing_only_the_main_process_leaves_no_worker_and_resumes(uninterrupted, tmp_path, sig) -> None:
    _, want = uninterrupted
    _kill_and_resume(tmp_path / "killed", want, [], main_only=sig)


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid``, from /proc."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[0] != "Z":
                parent[int(d.name)] = int(fields[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, pp in parent.items() if pp in frontier} - out
        out |= frontier
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for q in pids:
        try:
            state = Path(f"/proc/{q}/stat").read_text()
        except OSError:
            continue
        if state[state.rindex(")") + 2] != "Z":
            alive.add(q)
    return alive


def _kill_and_resume(out: Path, want: dict, args: list[str], keys: tuple = KEYS, main_only: int = 0) -> None:
    p = anytime("run", "--quick", "--out", str(out), *args)
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:
        if len(list((out / "runs").glob("*.json"))) >= 1:
            break
        time.sleep(0.05)
    assert p.poll() is None, "the study finished before it could be killed"
    if main_only:
        workers = _descendants(p.pid)
        assert workers, "the study has no worker processes"
        os.kill(p.pid, main_only)
        p.wait()
        deadline = time.time() + 10
        while _alive(workers) and time.time() < deadline:
            time.sleep(0.05)
        assert not _alive(workers), "workers outlived the study's main process"
    else:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
    done = len(list((out / "runs").glob("*.json")))
    assert 1 <= done < 4 and not (out / "results.json").exists()
    q = anytime("run", "--quick", "--out", str(out), *args)
    _, err = q.communicate(timeout=300)
    assert q.returncode == 0, err
    assert f"{done} done before, {4 - done} to run" in err
    got = json.loads((out / "results.json").read_text())
    assert {k: got[k] for k in keys} == {k: want[k] for k in keys}


def test_dask_local_cluster_gives_the_same_runs(tmp_path) -> None:
    pytest.importorskip("distributed")
    sc = quick(load("table1"))
    import dataclasses

    sc = dataclasses.replace(sc, anytime=dataclasses.replace(sc.anytime, record=False, block_eval_episodes=50))
    a = run_study(sc, tmp_path / "local", seeds=1, workers=2, executor="local", progress=False)
    b = run_study(sc, tmp_path / "dask", seeds=1, workers=2, executor="dask", progress=False)
    assert comparable(a) == comparable(b)
    assert a["blocks"][0]["p_value"] is None  # one seed: no test


def test_turn_monitor_and_case_based_restarts_run(tmp_path) -> None:
    import dataclasses

    from anytime_learning.experiments.loop.anytime import run

    sc = quick(load("table1"))
    lc = dataclasses.replace(sc.learning, restart=dataclasses.replace(sc.learning.restart, policy="case"))
    sc = dataclasses.replace(sc, learning=lc, monitor=dataclasses.replace(sc.monitor, turn=True),
                             anytime=dataclasses.replace(sc.anytime, episodes=60, schedule=sc.anytime.schedule[:2]
                                                         + (dataclasses.replace(sc.anytime.schedule[2], last=60),),
                                                         block_eval_episodes=20, record=False))  # fmt: skip
    r = run(sc, "anytime", 0)
    assert r["restarts"] and all(0 < e["max_turn_deg"] <= 180 for e in r["restarts"])
    assert len(r["blocks"]) == 6
