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


class Policy(Protocol):
    def reset(self, n: int) -> None: ...

    def act(self, readings: T.Readings) -> tuple[np.ndarray, np.ndarray]:
        """Return the commanded turn (radians, relative) and speed for every episode."""
        ...


class Mover(Protocol):
    """How commands become motion: instantly (model) or through forces (physics)."""

    effects: Effects
    pos: np.ndarray  # (2, N, 2)
    heading: np.ndarray  # (2, N)
    turn_rate: np.ndarray  # (2, N) rad per step
    speed: np.ndarray  # (2, N) water-relative speed
    vel: np.ndarray  # (2, N, 2) ground velocity

    def reset(self, placement: T.Placement) -> None: ...

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None: ...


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
        return out


@dataclass
class Outcome:
    payoff: np.ndarray  # (N,)
    tracked: np.ndarray  # (N, T) bool
    detected_at: np.ndarray  # (N,) step of detection, -1 if never
    trace: Trace | None = None


def rollout(
    mover: Mover,
    policy: Policy,
    task: T.TaskParams,
    speed: T.TargetSpeed,
    noise: T.EpisodeNoise,
    trace: bool = False,
) -> Outcome:
    """Run a batch of episodes in lock-step and score them."""
    n, steps = noise.n, task.steps
    if noise.steps.shape[0] < steps:
        raise ValueError(f"noise drawn for {noise.steps.shape[0]} steps, task has {steps}")
    c = T.constants(task)
    z, rows = noise.steps, noise.rows
    placement = T.place(task, speed, noise)
    mover.reset(placement)
    policy.reset(n)
    cmd_h = placement.heading.copy()
    cmd_s = placement.speed.copy()
    detected = np.zeros(n, dtype=bool)
    detected_at = np.full(n, -1, dtype=np.int64)
    tracked = np.zeros((n, steps), dtype=bool)
    drawn = np.zeros(n, dtype=bool)
    delay = delay_steps(mover.effects)
    bias = range_bias(mover.effects)
    queue: list[tuple[np.ndarray, np.ndarray]] = []
    tr = Trace() if trace else None
    for t in range(steps):
        if tr is not None:
            tr.pos.append(mover.pos.copy())
            tr.heading.append(mover.heading.copy())
            tr.turn_rate.append(mover.turn_rate.copy())
            tr.speed.append(mover.speed.copy())
            tr.vel.append(mover.vel.copy())
        values = np.empty((4, n))
        T.read_sensors(c, z, rows, t, mover.pos, mover.heading, mover.speed[T.TARGET], bias, values)
        readings = T.Readings(t, values)
        turn, spd = policy.act(readings)
        if tr is not None:
            tr.act_turn.append(turn.copy())
            tr.act_speed.append(spd.copy())
        if delay:
            queue.append((turn, spd))
            if len(queue) > delay:
                turn, spd = queue.pop(0)
            else:
                turn, spd = np.zeros(n), mover.speed[T.TRACKER].copy()
        cmd_h[T.TRACKER] = T.wrap_angle(mover.heading[T.TRACKER] + turn)
        cmd_s[T.TRACKER] = spd
        T.target_command(c, speed.mean, speed.sd, z, rows, t, cmd_h, cmd_s, detected, mover.pos, drawn)
        mover.move(cmd_h, cmd_s)
        T.detect_and_track(c, z, rows, t, mover.pos, mover.speed[T.TRACKER], detected, detected_at, tracked)
        if tr is not None:
            tr.cmd_heading.append(cmd_h.copy())
            tr.cmd_speed.append(cmd_s.copy())
            tr.readings.append(readings)
            tr.detected.append(detected.copy())
            tr.speed_drawn.append(drawn.copy())
    if tr is not None:
        tr.pos.append(mover.pos.copy())
        tr.heading.append(mover.heading.copy())
        tr.turn_rate.append(mover.turn_rate.copy())
        tr.speed.append(mover.speed.copy())
        tr.vel.append(mover.vel.copy())
    return Outcome(payoff=T.payoff(task, tracked), tracked=tracked, detected_at=detected_at, trace=tr)
