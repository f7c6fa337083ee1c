"""Rule strategies played on the kinematic model in one compiled call: the learner's hot loop.

A backend of ``world.rollout.rollout``: a :class:`agents.decision.RulePolicy` on a :class:`KinematicModel`
(without actuation delay, and without a trace) plays through :func:`play`, which runs every step of every
episode inside one compiled loop, built from the same per-step kernels as the generic loop (sensing,
:func:`agents.tables.decide`, the target's command, ``move_one``, detection), so the results are
the same to the bit (``tests/test_playout.py`` holds them equal). Two things make it cheaper:

- no Python between steps;
- the target's path is shared. Until it detects the tracker, the target's moves depend on its own
  episode's draws only, so every strategy that plays the same episode sees the same target: its
  path is computed once per episode, not once per strategy. After detection it flees, and each
  episode moves its own target from there.

Anything else (the physics world, a delay queue, a trace, another policy) goes to the generic loop.
"""

from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np

from ..world import task as T
from ..world.borrowed import borrowed
from ..world.effects import delay_steps, range_bias
from ..world.model import M_RESIDUAL, KinematicModel, move_one, step_kept
from ..world.residual_terms import WIDTH
from ..world.rollout import Mover, Outcome, Policy
from .sensors import N_SENSORS, time_value
from .tables import SCALES, Choice, RuleTables, decide


class Draws(NamedTuple):
    """The episodes' uniforms (steps, columns, rows), each episode's row, and its slot among the shared paths."""

    z: np.ndarray
    rows: np.ndarray
    slot: np.ndarray


class State(NamedTuple):
    """Both agents' state (agent, episode, ...) as the model holds it, and the commands they walk on."""

    pos: np.ndarray
    heading: np.ndarray
    turn_rate: np.ndarray
    speed: np.ndarray
    vrel: np.ndarray
    prev: np.ndarray
    cmd_h: np.ndarray
    cmd_s: np.ndarray


class Setting(NamedTuple):
    """What the episodes play in: the task's constants, the target's speed law, the steps, the range sensor's bias,
    the model's tables (member, agent, ...) and each episode's member."""

    c: np.ndarray
    mean: float
    sd: float
    steps: int
    bias: float
    m: np.ndarray
    member: np.ndarray


class Decision(NamedTuple):
    """What the rules' decision needs per step: the compiled strategies (``RuleTables``), each episode's strategy,
    the time sensor's value per step, each episode's last turn, the bid bias and its draws (steps, N; none at inf)."""

    tables: RuleTables
    group: np.ndarray
    t_values: np.ndarray
    last_turn: np.ndarray
    bid_bias: float
    u: np.ndarray


class Score(NamedTuple):
    """Per episode and step, whether the target was tracked; per episode, whether and when it detected the tracker."""

    tracked: np.ndarray
    detected: np.ndarray
    detected_at: np.ndarray


MIN_CHUNK = 100  # episodes a thread gets at least: fewer are not worth waking it for


def compiled(mover: Mover) -> bool:
    """Can a rule policy play on this mover in the compiled loop?"""
    return isinstance(mover, KinematicModel) and delay_steps(mover.effects) == 0


def play(mover: Mover, policy: Policy, task: T.TaskParams, speed: T.TargetSpeed, noise: T.EpisodeNoise,
         threads: int = 1) -> Outcome | None:  # fmt: skip
    """A rule policy's (``agents.decision.RulePolicy``, which calls this) episodes in one compiled call, or
    ``None`` where :func:`compiled` says no (the caller then steps the
    generic loop); with ``threads`` > 1, chunks of episodes step on that many threads (the results do not depend
    on it)."""
    if not compiled(mover):
        return None
    assert isinstance(mover, KinematicModel)
    n, steps = noise.n, task.steps
    if noise.steps.shape[0] < steps:
        raise ValueError(f"noise drawn for {noise.steps.shape[0]} steps, task has {steps}")
    placement = T.place(task, speed, noise)
    mover.reset(placement)
    policy.reset(n)
    rows = noise.rows
    _, first, slot = np.unique(rows, return_index=True, return_inverse=True)
    tb = policy.tables
    t_values = np.array([time_value(t, policy.steps) for t in range(steps)], np.int64)
    u = policy.rng.random((steps, n)) if not np.isinf(policy.bid_bias) else np.empty((steps, 0))
    sensed = np.empty((steps, N_SENSORS, n), np.int64)
    tracked = np.zeros((n, steps), dtype=bool)
    detected_at = np.full(n, -1, dtype=np.int64)
    c, model, member = T.constants(task), mover.tables, mover.member
    cmd_h, cmd_s = placement.heading.copy(), placement.speed.copy()
    state = (mover.pos, mover.heading, mover.turn_rate, mover.speed, mover.vrel, mover.prev, cmd_h, cmd_s)
    one = (T.TARGET, first)
    start = State(*(a[one] for a in state))  # each episode's target where its first run starts
    paths = _target_paths(c, speed.mean, speed.sd, noise.steps, rows[first], steps, start, model[member[first], T.TARGET])
    args = (
        paths, Setting(c, speed.mean, speed.sd, steps, range_bias(mover.effects), model, member),
        Draws(noise.steps, rows, slot.astype(np.int64)), State(*state),
        Decision(tb, policy.group, t_values, policy.last_turn, policy.bid_bias, u),
        Choice(policy.turn_out, policy.speed_out, policy.fired, policy.kind, sensed),
        Score(tracked, np.zeros(n, dtype=bool), detected_at),
    )  # fmt: skip
    chunks = min(threads, max(1, n // MIN_CHUNK))
    bounds = np.linspace(0, n, chunks + 1).astype(np.int64)
    _side_by_side([lambda j=j: _steps(bounds[j], bounds[j + 1], *args) for j in range(chunks)])
    if policy.record:
        policy.sensed = list(sensed)
    return Outcome(payoff=T.payoff(task, tracked), tracked=tracked, detected_at=detected_at)


def _side_by_side(work: list) -> None:
    """Run the calls at once: the first on this thread, the others on threads of their own (the kernels hold no
    GIL). A thread per call, started and joined here, so nothing outlives the call (a forked worker inherits no
    pool); the first error raised in any of them is raised here."""
    errors: list[BaseException] = []

    def run(call) -> None:
        try:
            call()
        except BaseException as e:
            errors.append(e)

    others = [threading.Thread(target=run, args=(call,)) for call in work[1:]]
    for th in others:
        th.start()
    run(work[0])
    for th in others:
        th.join()
    if errors:
        raise errors[0]


@T.jit
def _target_paths(c, mean, sd, z, rows, steps, start, m):
    """The undetected target of each episode ``rows[j]``, from its start (``start``, a :class:`State` of one
    agent; ``m[j]`` the target's row of the episode's member of the model's tables): its state after every step,
    (steps, episodes, 9 + 2 x depth): x, y, heading, turn rate, vx, vy, speed, the commanded heading and speed
    it walks on, and the (turn, speed) commands it keeps (``world.model.step_kept``), oldest first."""
    pos, heading, turn_rate, _, vrel, prev, cmd_h, cmd_s = start
    d = prev.shape[1]
    out = np.empty((steps, rows.shape[0], 9 + 2 * d))
    f = np.empty(4 * WIDTH)
    kept = np.empty((d, 2))
    for j in range(rows.shape[0]):
        r = rows[j]
        px, py, hd, tr = pos[j, 0], pos[j, 1], heading[j], turn_rate[j]
        vx, vy, ch, cs = vrel[j, 0], vrel[j, 1], cmd_h[j], cmd_s[j]
        kept[:, :] = prev[j]
        for t in range(steps):
            ch, cs, _ = T.target_at(c, mean, sd, False, 0.0, 0.0, ch, cs, z, t, r)
            px, py, hd, tr, vx, vy, v = step_kept(px, py, hd, tr, vx, vy, kept, ch, cs, m[j], f)
            o = out[t, j]
            o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8] = px, py, hd, tr, vx, vy, v, ch, cs
            for q in range(d):
                o[9 + 2 * q], o[10 + 2 * q] = kept[q, 0], kept[q, 1]
    return out


@T.jit
def _steps(lo, hi, paths, setting, draws, state, decision, out, score):
    """Every step of episodes ``lo`` to ``hi``, in the generic loop's order (``world.rollout.Episodes.step``), in the
    :class:`Setting`: episode ``i`` moves with the model's member ``m[member[i]]`` and decides by ``decision``
    (:class:`Decision`). ``out`` is the decision's :class:`Choice`, with the coarse values of every step (steps, 6, N)
    in place of one step's."""
    c, mean, sd, steps, bias, m, member = setting
    tb, group, t_values, last_turn, bid_bias, u = decision
    z, rows, slot = draws.z, draws.rows, draws.slot
    pos, heading, turn_rate, speed, vrel, prev, cmd_h, cmd_s = state
    out_turn, out_speed, fired, kind, sensed = out.turn, out.speed, out.fired, out.kind, out.values
    tracked, detected, detected_at = score.tracked, score.detected, score.detected_at
    readings = np.empty((4, hi - lo))
    depth = prev.shape[2]
    me, it = T.TRACKER, T.TARGET
    e = slice(lo, hi)
    drawn = u.shape[1] > 0  # a finite bid bias: one draw per episode and step

    f = np.empty(4 * WIDTH)

    # Episodes member by member, each member's tables borrowed once per step (``world.borrowed``): a view per
    # episode costs two atomic reference counts, and they were half the time of this loop.
    by_member = lo + np.argsort(member[lo:hi], kind="mergesort")
    m_me, m_it = borrowed(m[0, me]), borrowed(m[0, it])  # typed here; each step borrows its members' rows below

    def move(a, i, mr):  # a closure: compiled inline, without passing the arrays
        if mr[M_RESIDUAL] == 0.0:  # nothing reads the kept commands: no view of them
            x, y, h, w, vx, vy, v = move_one(pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0],
                                             vrel[a, i, 1], cmd_h[a, i], cmd_s[a, i], mr)  # fmt: skip
        else:
            x, y, h, w, vx, vy, v = step_kept(pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0],
                                              vrel[a, i, 1], prev[a, i], cmd_h[a, i], cmd_s[a, i], mr, f)  # fmt: skip
        pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1] = x, y, h, w, vx, vy
        speed[a, i] = v

    for t in range(steps):
        T.read_sensors(c, z, rows[e], t, pos[:, e], heading[:, e], speed[it, e], bias, readings)
        decide(tb, SCALES, group[e], readings, t, t_values[t], last_turn[e], bid_bias, u[t, e] if drawn else u[t],
               Choice(out_turn[e], out_speed[e], fired[e], kind[e], sensed[t][:, e]))  # fmt: skip
        j = -1
        for k in range(hi - lo):
            i = by_member[k]
            if member[i] != j:
                j = member[i]
                m_me, m_it = borrowed(m[j, me]), borrowed(m[j, it])
            r = rows[i]
            cmd_h[me, i] = T.tracker_heading(heading[me, i], out_turn[i])
            cmd_s[me, i] = out_speed[i]
            if detected[i]:  # flight, from where both stand before the move: this episode's own target
                cmd_h[it, i], cmd_s[it, i], _ = T.target_at(
                    c, mean, sd, True, pos[it, i, 0] - pos[me, i, 0], pos[it, i, 1] - pos[me, i, 1], cmd_h[it, i],
                    cmd_s[it, i], z, t, r,
                )  # fmt: skip
                move(it, i, m_it)
            else:  # the shared path
                w = slot[i]  # indexed in place: a view of the row would cost its reference counts per episode
                pos[it, i, 0], pos[it, i, 1] = paths[t, w, 0], paths[t, w, 1]
                heading[it, i], turn_rate[it, i] = paths[t, w, 2], paths[t, w, 3]
                vrel[it, i, 0], vrel[it, i, 1], speed[it, i] = paths[t, w, 4], paths[t, w, 5], paths[t, w, 6]
                cmd_h[it, i], cmd_s[it, i] = paths[t, w, 7], paths[t, w, 8]
                for q in range(depth):
                    prev[it, i, q, 0], prev[it, i, q, 1] = paths[t, w, 9 + 2 * q], paths[t, w, 10 + 2 * q]
            move(me, i, m_me)
        T.detect_and_track(c, z, rows[e], t, pos[:, e], speed[me, e], detected[e], detected_at[e], tracked[e])
