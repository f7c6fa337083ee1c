"""Compile the kernels once, in the main process, before a study's workers start.

Numba compiles a kernel on its first call and caches the machine code on disk. Without this step, every
worker of a fresh install compiles every kernel at once, each on its own, with nothing on the screen; with
it, one process compiles (or loads the cache, in about a second), and the workers load what it wrote.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

from ...agents.playout import MIN_CHUNK
from ..config.scenario import Scenario
from ..loop.anytime import run
from ..runtime.files import tie_to_parent


def tiny(scenario: Scenario, threads: int = 1) -> Scenario:
    """The scenario at the smallest size that still calls every kernel its runs call: each segment (so each effect's
    physics) for a few episodes, the first long enough for the model monitor's calibration and first check, a small
    population, few scoring episodes (enough for two threads' chunks with ``threads`` > 1), no recording."""
    ac, mm = scenario.anytime, scenario.monitor.model
    first = max(mm.calibrate_after, mm.min_episodes) + mm.check_every + 1 if "anytime_model" in ac.conditions else 3
    sched, k = [], 1
    for i, s in enumerate(ac.schedule):
        n = first if i == 0 else 2
        sched.append(dataclasses.replace(s, first=k, last=k + n - 1))
        k += n
    anytime = dataclasses.replace(ac, episodes=k - 1, schedule=tuple(sched), block=k - 1, block_eval_episodes=20,
                                  adopt_episodes=10, learning_episodes_per_executed=8, record=False)  # fmt: skip
    extract = 2 * MIN_CHUNK if threads > 1 else 10  # the threaded playout runs only on as many episodes
    robust = dataclasses.replace(scenario.learning.robust, models=min(scenario.learning.robust.models, 2))
    learning = dataclasses.replace(scenario.learning, population=4, episodes=2, hypothesis_episodes=extract, elitism=1,
                                   hypothesis_every=1, robust=robust)  # fmt: skip
    return dataclasses.replace(scenario, anytime=anytime, learning=learning)


def compile_before_workers(scenario: Scenario, progress: bool = True, threads: int = 1) -> float:
    """:func:`compile_kernels` in a fresh process of its own, which dies with this one: the caller's process, whose
    workers are forked from it, stays as it was (no compiled code, no threads started; a fork copies neither well).
    It is only a head start: if it fails, the runs compile what they need, and the study goes on."""
    ctx = multiprocessing.get_context("spawn")
    t0 = time.perf_counter()
    interrupted = []

    def interrupt(signum: int, frame: object) -> None:  # as Python's own, and remembered: an interrupt that reached
        interrupted.append(signum)  # the compile process too breaks its pool, and that error must not hide it
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGINT, interrupt) if threading.current_thread() is threading.main_thread() else None
    try:
        with ProcessPoolExecutor(1, mp_context=ctx, initializer=tie_to_parent, initargs=(os.getpid(),)) as pool:
            return pool.submit(compile_kernels, scenario, progress, threads).result()
    except Exception as e:  # any failure of the head start leaves the runs to compile
        if interrupted:
            raise KeyboardInterrupt from None
        if progress:
            print(f"\ncompiling the kernels ahead failed ({type(e).__name__}: {str(e)[:120]}); the runs compile them",
                  file=sys.stderr, flush=True)  # fmt: skip
        return time.perf_counter() - t0
    finally:
        if before is not None:
            signal.signal(signal.SIGINT, before)


def compile_kernels(scenario: Scenario, progress: bool = True, threads: int = 1) -> float:
    """One tiny run of each of the scenario's conditions, as the runs will be made; returns its seconds."""
    t0 = time.perf_counter()
    if progress:
        print("compiling the kernels (once after an install or an edit; later runs load them) ...", end=" ",
              file=sys.stderr, flush=True)  # fmt: skip
    small = tiny(scenario, threads)
    for condition in scenario.anytime.conditions:
        run(small, condition, 0, threads=threads)
    s = time.perf_counter() - t0
    if progress:
        print(f"{s:.1f} s", file=sys.stderr, flush=True)
    return s
