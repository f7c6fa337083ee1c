"""One episode loop for both worlds: sense, decide, move, detect, track, pay.

The loop is the same in the physics world and in the kinematic model; only the ``Mover`` differs.
The world never sees the agent: a policy is anything with ``reset(n)`` and ``act(readings)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from . import task as T
from .effects import Effects, delay_steps, range_bias


class Policy:
    """What plays the tracker: ``reset(n)`` before a batch of episodes, ``act(readings)`` at every step; the world
    sees no more of it. A policy with a compiled way through the whole loop on some movers returns its outcome
    from :meth:`playout` (``agents.decision.RulePolicy`` on the kinematic model); :func:`rollout` then uses it."""

    def reset(self, n: int) -> None:
        raise NotImplementedError

    def act(self, readings: T.Readings) -> tuple[np.ndarray, np.ndarray]:
        """Return the commanded turn (radians, relative) and speed for every episode."""
        raise NotImplementedError

    def playout(self, mover: Mover, task: T.TaskParams, speed: T.TargetSpeed, noise: T.EpisodeNoise,
                threads: int) -> Outcome | None:  # fmt: skip
        """The whole batch played in one go, the same to the bit as the generic loop, or ``None``: no such way."""
        return None


class Mover(Protocol):
    """How commands become motion: instantly (model) or through forces (physics)."""

    effects: Effects
    pos: np.ndarray  # (2, N, 2)
    heading: np.ndarray  # (2, N)
    turn_rate: np.ndarray  # (2, N) rad per step
    speed: np.ndarray  # (2, N) water-relative speed
    vel: np.ndarray  # (2, N, 2) ground velocity
    actuators: np.ndarray | None  # (2, N, 2) thrust and rudder of the last move, where the mover has actuators

    def reset(self, placement: T.Placement) -> None: ...

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None: ...

    def occluded(self) -> np.ndarray | None:
        """Per episode, whether something blocks the tracker's line of sight (``None``: nothing can)."""
        ...


@dataclass
class Trace:
    """Everything that happened, step by step (only filled when asked for)."""

    pos: list[np.ndarray] = field(default_factory=list)  # T+1 x (2, N, 2)
    heading: list[np.ndarray] = field(default_factory=list)  # T+1 x (2, N)
    turn_rate: list[np.ndarray] = field(default_factory=list)  # T+1 x (2, N) angular velocity, rad per step
    speed: list[np.ndarray] = field(default_factory=list)  # T+1 x (2, N)
    vel: list[np.ndarray] = field(default_factory=list)  # T+1 x (2, N, 2) ground velocity
    act_turn: list[np.ndarray] = field(default_factory=list)  # T x (N,) the policy's turn, before any delay
    act_speed: list[np.ndarray] = field(default_factory=list)  # T x (N,)
    cmd_heading: list[np.ndarray] = field(default_factory=list)  # T x (2, N)
    cmd_speed: list[np.ndarray] = field(default_factory=list)  # T x (2, N)
    readings: list[T.Readings] = field(default_factory=list)
    detected: list[np.ndarray] = field(default_factory=list)  # T x (N,)
    speed_drawn: list[np.ndarray] = field(default_factory=list)  # T x (N,) new speed drawn
    occluded: list[np.ndarray] = field(default_factory=list)  # T x (N,) line of sight blocked (worlds with obstacles)
    actuators: list[np.ndarray] = field(default_factory=list)  # T x (2, N, 2) thrust and rudder (the physics world)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {
            k: np.stack(getattr(self, k))
            for k in (
                "pos",
                "heading",
                "turn_rate",
                "speed",
                "vel",
                "act_turn",
                "act_speed",
                "cmd_heading",
                "cmd_speed",
                "detected",
                "speed_drawn",
            )
        }
        for k in ("range", "bearing", "heading", "speed"):
            out[f"read_{k}"] = np.stack([getattr(r, k) for r in self.readings])
        for k in ("occluded", "actuators"):
            if getattr(self, k):
                out[k] = np.stack(getattr(self, k))
        return out


@dataclass
class Outcome:
    payoff: np.ndarray  # (N,)
    tracked: np.ndarray  # (N, T) bool
    detected_at: np.ndarray  # (N,) step of detection, -1 if never
    trace: Trace | None = None


class Episodes:
    """A batch of episodes stepped from outside: ``readings()``, then ``step(turn, speed)``, ``steps``
    times. ``rollout`` drives it with a policy; an environment that hands the decision to a caller
    (``world.envs``) drives the same object, so both run the same loop."""

    def __init__(self, mover: Mover, task: T.TaskParams, speed: T.TargetSpeed, noise: T.EpisodeNoise, trace: bool = False) -> None:
        n, steps = noise.n, task.steps
        if noise.steps.shape[0] < steps:
            raise ValueError(f"noise drawn for {noise.steps.shape[0]} steps, task has {steps}")
        self.mover, self.task, self.speed, self.n = mover, task, speed, n
        self._c = T.constants(task)
        self._z, self._rows = noise.steps, noise.rows
        placement = T.place(task, speed, noise)
        mover.reset(placement)
        self.cmd_h = placement.heading.copy()
        self.cmd_s = placement.speed.copy()
        self.detected = np.zeros(n, dtype=bool)
        self.detected_at = np.full(n, -1, dtype=np.int64)
        self.tracked = np.zeros((n, steps), dtype=bool)
        self._drawn = np.zeros(n, dtype=bool)
        self._delay = delay_steps(mover.effects)
        self._bias = range_bias(mover.effects)
        self._queue: list[tuple[np.ndarray, np.ndarray]] = []
        self.trace = Trace() if trace else None
        self.t = 0
        self._readings: T.Readings | None = None

    @property
    def done(self) -> bool:
        return self.t >= self.task.steps

    def readings(self) -> T.Readings:
        """The sensors at the start of the current step (read once per step)."""
        if self.done:
            raise RuntimeError("the episodes are over")
        if self._readings is None:
            mover, tr = self.mover, self.trace
            if tr is not None:
                tr.pos.append(mover.pos.copy())
                tr.heading.append(mover.heading.copy())
                tr.turn_rate.append(mover.turn_rate.copy())
                tr.speed.append(mover.speed.copy())
                tr.vel.append(mover.vel.copy())
            values = np.empty((4, self.n))
            T.read_sensors(self._c, self._z, self._rows, self.t, mover.pos, mover.heading, mover.speed[T.TARGET],
                           self._bias, values)  # fmt: skip
            blocked = mover.occluded()
            if blocked is not None:  # a blocked line of sight reads as out of range
                values[T.R_RANGE, blocked] = np.inf
                if tr is not None:
                    tr.occluded.append(blocked)
            self._readings = T.Readings(self.t, values)
        return self._readings

    def step(self, turn: np.ndarray, spd: np.ndarray) -> None:
        """Apply the tracker's turn (radians, relative) and speed command; move, detect, track."""
        readings = self.readings()
        mover, tr, t, c, z, rows = self.mover, self.trace, self.t, self._c, self._z, self._rows
        if tr is not None:
            tr.act_turn.append(turn.copy())
            tr.act_speed.append(spd.copy())
        if self._delay:
            self._queue.append((turn, spd))
            if len(self._queue) > self._delay:
                turn, spd = self._queue.pop(0)
            else:
                turn, spd = np.zeros(self.n), mover.speed[T.TRACKER].copy()
        cmd_h, cmd_s = self.cmd_h, self.cmd_s
        cmd_h[T.TRACKER] = T.tracker_headings(mover.heading[T.TRACKER], turn)
        cmd_s[T.TRACKER] = spd
        T.target_command(c, self.speed.mean, self.speed.sd, z, rows, t, cmd_h, cmd_s, self.detected, mover.pos, self._drawn)
        mover.move(cmd_h, cmd_s)
        if tr is not None and mover.actuators is not None:
            tr.actuators.append(mover.actuators.copy())
        T.detect_and_track(c, z, rows, t, mover.pos, mover.speed[T.TRACKER], self.detected, self.detected_at, self.tracked)
        if tr is not None:
            tr.cmd_heading.append(cmd_h.copy())
            tr.cmd_speed.append(cmd_s.copy())
            tr.readings.append(readings)
            tr.detected.append(self.detected.copy())
            tr.speed_drawn.append(self._drawn.copy())
        self.t += 1
        self._readings = None

    def outcome(self) -> Outcome:
        """The payoffs (once every step is played)."""
        if not self.done:
            raise RuntimeError(f"step {self.t} of {self.task.steps}: the episodes are not over")
        tr, mover = self.trace, self.mover
        if tr is not None and len(tr.pos) == self.task.steps:
            tr.pos.append(mover.pos.copy())
            tr.heading.append(mover.heading.copy())
            tr.turn_rate.append(mover.turn_rate.copy())
            tr.speed.append(mover.speed.copy())
            tr.vel.append(mover.vel.copy())
        return Outcome(payoff=T.payoff(self.task, self.tracked), tracked=self.tracked, detected_at=self.detected_at, trace=tr)


def episodes_of(arrays: dict[str, np.ndarray], idx: slice | np.ndarray) -> dict[str, np.ndarray]:
    """Episodes ``idx`` of ``Trace.arrays()`` (plus any per-episode ``(N,)`` arrays such as payoffs).

    Time-major arrays carry the episode on axis 1 when they have no agent axis, else on axis 2."""
    axis = lambda v: 0 if v.ndim == 1 else (1 if v.ndim == 2 else 2)
    return {k: v[(slice(None),) * axis(v) + (idx,)] for k, v in arrays.items()}


def rollout(
    mover: Mover,
    policy: Policy,
    task: T.TaskParams,
    speed: T.TargetSpeed,
    noise: T.EpisodeNoise,
    trace: bool = False,
    threads: int = 1,
    generic: bool = False,
) -> Outcome:
    """Run a batch of episodes in lock-step and score them: through the policy's own compiled loop where it has
    one for this mover (not with a ``trace``; ``threads`` there), else step by step. ``generic`` steps even then:
    the reference the compiled loops are held to."""
    if not (trace or generic) and (out := policy.playout(mover, task, speed, noise, threads)) is not None:
        return out
    ep = Episodes(mover, task, speed, noise, trace)
    policy.reset(ep.n)
    while not ep.done:
        ep.step(*policy.act(ep.readings()))
    return ep.outcome()
