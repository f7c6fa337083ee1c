"""The lesion study: anytime vs baseline over paired seeds, in worker processes or on Dask.

Each finished run is written at once (its JSON atomically, its recording by rename), so a study
that is killed and started again with the same ``--out`` keeps those runs and redoes the rest;
runs are deterministic, so the results are the same as those of an uninterrupted study.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import os
import queue
import shutil
import sys
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ...agents.rules import is_finite_number, is_whole_number
from ...world.errors import InputError
from ...world.physics import physics_path
from ..config.scenario import Scenario, config_hash, dump
from ..config.schema import ConfigError, read_json
from ..loop.anytime import run
from ..runtime.build import check_learner_memory
from ..runtime.files import note, tie_to_parent, write_json_atomic, write_text_atomic
from ..runtime.progress import bar
from .figure import figure4
from .segments import segments
from .warm import compile_before_workers

EXECUTORS = ("local", "dask")


def quick(scenario: Scenario) -> Scenario:
    """A small preset for smoke tests: the schedule at a fifth of its length (its changes moved to whole blocks), 2 seeds.

    The speed monitor's window shrinks with it (50 to 25 samples, a test every 10): at about 2.5 speed samples
    per executed episode, 50 samples would take the whole of a shortened segment to refit after a restart.
    """
    sched = []
    b = scenario.anytime.block
    end = lambda last: round(last / 5 / b) * b  # a fifth, in whole blocks: no block crosses a change
    for k, s in enumerate(scenario.anytime.schedule):
        first = end(s.first - 1) + 1
        if end(s.last) < first:
            raise ConfigError(f"--quick: anytime.schedule[{k}] (episodes {s.first}-{s.last}) has no block of {b} left "
                              "at a fifth of its length; run the scenario without --quick")  # fmt: skip
        sched.append(dataclasses.replace(s, first=first, last=end(s.last)))
    ac = dataclasses.replace(scenario.anytime, episodes=sched[-1].last, schedule=tuple(sched),
                             block_eval_episodes=200, adopt_episodes=50, seeds=2)  # fmt: skip
    mc = dataclasses.replace(scenario.monitor, window=min(scenario.monitor.window, 25),
                             test_every=min(scenario.monitor.test_every, 10))  # fmt: skip
    return dataclasses.replace(scenario, anytime=ac, monitor=mc)


def _job(scenario: Scenario, condition: str, seed: int, out: str, ticks: Any = None, threads: int = 1) -> dict:
    """One run in a worker; ``ticks`` (a queue, or None) hears every 10th executed episode."""
    runs = Path(out) / "runs"
    record = runs / f"{condition}-seed{seed}.rrd" if scenario.anytime.record else None

    def tick(k: int) -> None:
        if k % 10 == 0:
            ticks.put(10)

    return run(scenario, condition, seed, record=record, progress=tick if ticks is not None else None, threads=threads)


def _executor(kind: str, workers: int, scheduler: str | None) -> tuple[Executor, Any]:
    """The pool and what to close after it. Local workers die with this process (see ``tie_to_parent``);
    Dask's scratch space is a temporary folder outside ``--out``, removed when the study ends."""
    if kind == "local":
        return ProcessPoolExecutor(workers, initializer=tie_to_parent, initargs=(os.getpid(),)), None
    import dask  # imported here: dask is an optional extra ([dask])
    from distributed import Client, LocalCluster

    scratch = tempfile.mkdtemp(prefix="anytime-dask-")
    dask.config.set({"temporary-directory": scratch})
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=10)
            except (ValueError, TypeError) as e:
                raise ConfigError(f"--scheduler {scheduler[:60]!r}: not a scheduler address ({str(e)[:80]}); "
                                  "allowed: tcp://HOST:PORT") from None  # fmt: skip
            except (OSError, TimeoutError) as e:
                raise ConfigError(f"--scheduler {scheduler[:60]!r}: unreachable ({str(e)[:80]})") from None
            return client.get_executor(), (client, None, scratch)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1")
        client = Client(cluster)
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    return client.get_executor(), (client, cluster, scratch)


def run_study(
    scenario: Scenario,
    out: Path,
    seeds: int | None = None,
    workers: int = 2,
    executor: str = "local",
    scheduler: str | None = None,
    progress: bool = True,
    threads: int = 1,
) -> dict:
    """Every (condition, seed) run not already in ``out``, on ``workers`` processes with ``threads`` threads each
    for the learner's model episodes (the results do not depend on either)."""
    check_learner_memory(scenario)  # before any worker starts
    t0 = time.perf_counter()
    seeds = seeds or scenario.anytime.seeds
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    write_text_atomic(out / "config.yaml", dump(scenario))
    h = config_hash(scenario)
    conditions = scenario.anytime.conditions
    jobs = [(c, s) for s in range(seeds) for c in conditions]
    results: dict[tuple[str, int], dict] = {}
    todo = []
    n_blocks = -(-scenario.anytime.episodes // scenario.anytime.block)
    for c, s in jobs:
        f = out / "runs" / f"{c}-seed{s}.json"
        if f.exists():
            r, why = cached_run(f, h, c, s, n_blocks)
            if r is not None:
                results[(c, s)] = r
                continue
            if progress and why:
                print(f"{f}: {why}; running it again", file=sys.stderr, flush=True)
        todo.append((c, s))
    if progress:
        used = max(1, min(workers, len(todo), os.cpu_count() or 1)) if executor == "local" else workers
        print(f"{len(jobs)} runs: {len(results)} done before, {len(todo)} to run ({executor}, {used} workers)",
              file=sys.stderr, flush=True)  # fmt: skip
    compile_s = 0.0
    if todo:
        if executor == "local" or scheduler is None:  # a remote scheduler's workers do not share this disk's cache
            left = tuple(c for c in conditions if any(c == c_ for c_, _ in todo))
            ahead = dataclasses.replace(scenario, anytime=dataclasses.replace(scenario.anytime, conditions=left))
            compile_s = compile_before_workers(ahead, progress, threads)  # once, here: not in every worker at once
        _run_jobs(scenario, out, todo, results, len(jobs), h, workers, executor, scheduler, progress, threads)
    summary = aggregate(scenario, results, seeds)
    summary["wall_s"] = time.perf_counter() - t0  # all of it, the compile step included
    summary["compile_s"] = compile_s
    summary["runs_wall_s"] = {f"{c}-seed{s}": results[(c, s)]["wall_s"] for c, s in jobs}
    checks = sum(results[j].get("model_check_s", 0.0) for j in jobs)
    summary["model_check_s"] = checks
    summary["model_check_share"] = checks / max(sum(summary["runs_wall_s"].values()), 1e-9)  # of the runs' total time
    write_json_atomic(out / "results.json", summary)
    write_text_atomic(out / "blocks.csv", blocks_csv(summary))
    figure4(summary, scenario, out / "figure4.png")
    return summary


def _run_jobs(scenario: Scenario, out: Path, todo: list, results: dict, total: int, h: str, workers: int, executor: str,
              scheduler: str | None, progress: bool, threads: int = 1) -> None:  # fmt: skip
    """Run the missing runs; write each one's result as soon as it is finished."""
    workers = max(1, min(workers, len(todo), os.cpu_count() or 1))  # never more processes than jobs or cores
    pool, handle = _executor(executor, workers, scheduler)
    manager = _manager() if executor == "local" and progress else None
    ticks = manager.Queue() if manager is not None else None
    display = bar(len(todo) * scenario.anytime.episodes, "study", "episode", progress)
    try:
        futures: dict[Future, tuple[str, int]] = {pool.submit(_job, scenario, c, s, str(out), ticks, threads): (c, s)
                                             for c, s in todo}  # fmt: skip
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            while ticks is not None:
                try:
                    display.update(ticks.get_nowait())
                except queue.Empty:
                    break
            for fut in done:
                c, s = futures[fut]
                r = fut.result()
                r["config_hash"] = h
                rrd = out / "runs" / f"{c}-seed{s}.rrd"
                if rrd.exists():
                    note(rrd)  # written by the worker
                write_json_atomic(out / "runs" / f"{c}-seed{s}.json", r)
                results[(c, s)] = r
                if ticks is None:
                    display.update(scenario.anytime.episodes)
                if progress:
                    display.write(f"[{len(results)}/{total}] {c}-seed{s}: mean block score {np.mean(r['blocks']):.3f}, "
                                  f"{len(r['restarts'])} restarts, {len(r['adoptions'])} adoptions, {r['wall_s']:.1f} s",
                                  file=sys.stderr)  # fmt: skip
    finally:
        display.close()
        _close(pool, handle)
        if manager is not None:
            manager.shutdown()


def cached_run(f: Path, h: str, condition: str, seed: int, n_blocks: int) -> tuple[dict | None, str]:
    """A finished run's result if it is whole and made under this configuration, else (None, why)."""
    try:
        r = read_json(f)
    except InputError:
        return None, "not readable JSON"
    if not isinstance(r, dict):
        return None, "not a run result"
    if r.get("config_hash") != h:
        return None, ""  # another configuration: silently redone, as before
    blocks = r.get("blocks")
    ok_blocks = (isinstance(blocks, list) and len(blocks) == n_blocks
                 and all(isinstance(x, (int, float)) and not isinstance(x, bool) and 0.0 <= x <= 1.0 for x in blocks))  # fmt: skip
    if not ok_blocks:
        return None, f"blocks are not {n_blocks} scores in [0, 1]"
    if r.get("condition") != condition or r.get("seed") != seed:
        return None, "made for another condition or seed"
    for k in ("restarts", "adoptions", "model_fits", "disagreements", "performance_checks"):
        if not (isinstance(r.get(k, []), list) and all(isinstance(e, dict) for e in r.get(k, []))):
            return None, f"{k} is not a list of records"
    if not all(is_whole_number(e.get("episode")) and e["episode"] >= 1 for e in r.get("restarts", [])):
        return None, "a restart has no episode number"
    r.setdefault("restarts", [])
    r.setdefault("adoptions", [])
    if not is_finite_number(r.get("wall_s")):
        return None, "wall_s is not a number"
    return r, ""


def _close(pool: Executor, handle: Any) -> None:
    """Shut the process pool down, or close the Dask client (and the local cluster we started)."""
    if handle is None:
        pool.shutdown(wait=True)
        return
    client, cluster, scratch = handle
    try:
        client.close()
        if cluster is not None:
            cluster.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _manager() -> Any:
    """The progress queue's server process, tied to this process as the workers are."""
    from multiprocessing.managers import SyncManager

    m = SyncManager()
    m.start(tie_to_parent, (os.getpid(),))
    return m


SCORED_ONCE = (
    "once per strategy and segment: a block whose strategy scored an earlier block of its segment "
    "has that score (runs' block_scored_at)"
)
RESCORED = "every block on fresh episodes (anytime.rescore_repeats)"


def aggregate(scenario: Scenario, results: dict, seeds: int) -> dict:
    ac = scenario.anytime
    conditions = ac.conditions
    n_blocks = len(results[(conditions[0], 0)]["blocks"])
    blocks = []
    for b in range(n_blocks):
        first = b * ac.block + 1
        seg = ac.segment(first)
        fx = seg.effects if seg.effects is not None else scenario.world.physics.effects
        entry = {"block": b, "first_episode": first, "last_episode": min((b + 1) * ac.block, ac.episodes),
                 "env": _env(seg), "effects": fx.active()}  # fmt: skip
        for c in conditions:
            runs = [results[(c, s)]["blocks"][b] for s in range(seeds)]
            entry[c] = {"mean": float(np.mean(runs)), "runs": runs}
        entry["p_values"] = {f"{a} vs {z}": welch(entry[a]["runs"], entry[z]["runs"])
                             for a, z in itertools.combinations(_ordered(conditions), 2)}  # fmt: skip
        entry["p_value"] = entry["p_values"].get("anytime vs baseline")
        blocks.append(entry)
    keyed = lambda k: {f"{c}-seed{s}": results[(c, s)].get(k, []) for c in conditions for s in range(seeds)}
    schedule = [{"first": g.first, "last": g.last, **_env(g)} for g in ac.schedule]
    return {
        "conditions": list(conditions),
        "block": ac.block,
        "block_scoring": RESCORED if ac.rescore_repeats else SCORED_ONCE,
        "physics": {"vehicle": scenario.world.physics.vehicle, "path": physics_path()},
        "schedule": schedule,
        "blocks": blocks,
        "segments": segments(schedule, ac.block, blocks, _ordered(conditions)),
        "recovery": recovery(scenario, results, seeds),
        "restarts": keyed("restarts"),
        "adoptions": keyed("adoptions"),
        "model_fits": keyed("model_fits"),
        "disagreements": keyed("disagreements"),
        "performance_checks": keyed("performance_checks"),
        "seeds": seeds,
    }


def recovery(scenario: Scenario, results: dict, seeds: int) -> list[dict]:
    """Per schedule change and condition, averaged over runs:

    - ``detection_delay``: executed episodes from the change to the first restart at or after it
      (None for a condition that never restarts there);
    - ``recovery_episodes``: executed episodes from the change to the end of the first block whose
      score reaches 90% of the segment's final level (the mean of its last two blocks).
    """
    ac = scenario.anytime
    out = []
    for seg in ac.schedule[1:]:
        b0, b1 = (seg.first - 1) // ac.block, (seg.last - 1) // ac.block  # the segment's blocks
        entry = {"first_episode": seg.first, "env": _env(seg), "effects": seg.effects.active() if seg.effects is not None else []}
        for c in ac.conditions:
            delays, recov = [], []
            for s in range(seeds):
                r = results[(c, s)]
                eps = [e["episode"] for e in r["restarts"] if seg.first <= e["episode"] <= seg.last]
                delays.append(eps[0] - seg.first if eps else None)
                scores = r["blocks"][b0 : b1 + 1]
                level = 0.9 * float(np.mean(scores[-2:]))
                hit = next((i for i, x in enumerate(scores) if x >= level), len(scores) - 1)
                recov.append(min((b0 + hit + 1) * ac.block, seg.last) - seg.first + 1)
            seen = [d for d in delays if d is not None]
            entry[c] = {"detection_delay": float(np.mean(seen)) if seen else None, "detected": f"{len(seen)}/{seeds}",
                        "recovery_episodes": float(np.mean(recov)), "runs": {"detection_delay": delays,
                                                                               "recovery_episodes": recov}}  # fmt: skip
        out.append(entry)
    return out


def _env(seg: Any) -> dict:
    """A segment's environment: the target's speed distribution and, if the segment sets it, its turn range."""
    env = {"mean": seg.mean, "sd": seg.sd}
    return env if seg.max_turn_deg is None else {**env, "max_turn_deg": seg.max_turn_deg}


def _ordered(conditions: tuple[str, ...]) -> list[str]:
    """Conditions with the fuller monitor first, so each pair reads "more vs less"."""
    rank = {"anytime_model": 0, "anytime": 1, "baseline": 2}
    return sorted(conditions, key=lambda c: rank[c])


def welch(a: list[float], z: list[float]) -> float | None:
    """Welch's t-test p-value, or None with one seed or no variance."""
    if len(a) > 1 and (np.var(a) > 0 or np.var(z) > 0):
        return float(stats.ttest_ind(a, z, equal_var=False).pvalue)
    return None


def blocks_csv(summary: dict) -> str:
    seeds, conditions = summary["seeds"], summary["conditions"]
    pairs = list(summary["blocks"][0]["p_values"]) if summary["blocks"] else []
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["block", "first_episode", "last_episode", "env_mean", "env_sd", "effects",
                *[f"{c}_mean" for c in conditions], *[f"p {p}" for p in pairs],
                *[f"{c}_seed{s}" for c in conditions for s in range(seeds)]])  # fmt: skip
    for b in summary["blocks"]:
        w.writerow([b["block"], b["first_episode"], b["last_episode"], b["env"]["mean"], b["env"]["sd"], "+".join(b["effects"]),
                    *[b[c]["mean"] for c in conditions], *[b["p_values"][p] for p in pairs],
                    *[x for c in conditions for x in b[c]["runs"]]])  # fmt: skip
    return buf.getvalue()
