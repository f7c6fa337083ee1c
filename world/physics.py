"""The physics world (Pymunk): the operational environment, and the ground truth of the task.

Both agents are rigid bodies with mass and moment, driven by thrust, a sideways grip force and
torque, each bounded; so speed follows a command with lag and the turn rate is limited. All
episodes of a batch share one ``pymunk.Space`` (bodies have no shapes, so nothing collides), and
body state moves to and from numpy through ``pymunk.batch`` once per sub-step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymunk
import pymunk.batch as pb

from . import task as T
from .effects import Effects, current_velocity, drag_keep, slip_keep

_READ = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_WRITE = pb.BodyFields.FORCE | pb.BodyFields.TORQUE


@dataclass(frozen=True)
class BodyParams:
    """One agent's body and actuators. Time is in decision steps, distance in task units."""

    mass: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6})
    moment: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6})
    max_thrust: float = field(default=700.0, metadata={"min": 0.0, "max": 1e9, "doc": "force; accel = thrust / mass"})
    max_torque: float = field(default=60.0, metadata={"min": 0.0, "max": 1e9, "doc": "rad/step^2 times moment"})
    speed_time_constant: float = field(default=1.0, metadata={"min": 0.0, "max": 20.0})
    max_turn_rate_deg: float = field(default=45.0, metadata={"min": 1.0, "max": 3600.0})


@dataclass(frozen=True)
class PhysicsParams:
    substeps: int = field(default=8, metadata={"min": 1, "max": 100})
    tracker: BodyParams = BodyParams()
    target: BodyParams = BodyParams(max_thrust=1400.0, speed_time_constant=0.5, max_turn_rate_deg=60.0)
    effects: Effects = Effects()


class PhysicsWorld:
    """Steps a batch of episodes in one space; state arrays are (agent, episode, ...)."""

    def __init__(self, params: PhysicsParams = PhysicsParams()) -> None:
        self.params = params
        self.effects = params.effects
        self._dt = 1.0 / params.substeps
        bodies = (params.tracker, params.target)
        col = lambda f: np.array([f(b) for b in bodies])[:, None]
        self._mass = col(lambda b: b.mass)
        self._moment = col(lambda b: b.moment)
        self._thrust = col(lambda b: b.max_thrust)
        self._torque = col(lambda b: b.max_torque)
        self._rate = col(lambda b: np.deg2rad(b.max_turn_rate_deg))
        self._alpha = self._torque / self._moment
        tau = col(lambda b: b.speed_time_constant)
        with np.errstate(divide="ignore"):
            self._lag_keep = np.where(tau > 0, np.exp(-self._dt / np.maximum(tau, 1e-300)), 0.0)
        self._current = current_velocity(params.effects)
        self._drag = drag_keep(params.effects, self._dt)
        self._slip = slip_keep(params.effects, self._dt)

    def reset(self, placement: T.Placement) -> None:
        n = placement.pos.shape[1]
        if getattr(self, "_n", None) != n:
            self._build(n)
        h, v = placement.heading, placement.speed
        init = np.zeros((2, n, 6))
        init[..., 0] = h
        init[..., 1:3] = placement.pos
        init[..., 3] = v * np.cos(h) + self._current[0]
        init[..., 4] = v * np.sin(h) + self._current[1]
        buf = pb.Buffer()
        buf.set_float_buf(init)
        pb.set_space_bodies(self.space, _READ, buf)
        self._read()
        self._publish()

    def _build(self, n: int) -> None:
        """One space per batch size, reused across resets (building bodies is the slow part)."""
        self._n = n
        self.space = pymunk.Space()
        for bp in (self.params.tracker, self.params.target):
            for _ in range(n):
                self.space.add(pymunk.Body(bp.mass, bp.moment))
        self._rbuf = pb.Buffer()
        self._force = np.zeros((2, n, 3))
        self._wbuf = pb.Buffer()
        self._wbuf.set_float_buf(self._force)

    def _read(self) -> None:
        self._rbuf.clear()
        pb.get_space_bodies(self.space, _READ, self._rbuf)
        self._state = np.frombuffer(self._rbuf.float_buf(), dtype=np.float64).reshape(2, self._n, 6)

    def _publish(self) -> None:
        s = self._state
        self.heading = T.wrap_angle(s[..., 0])
        self.turn_rate = s[..., 5].copy()  # rad per step
        self.pos = s[..., 1:3].copy()
        self.vel = s[..., 3:5].copy()
        vrel = self.vel - self._current
        self.speed = np.hypot(vrel[..., 0], vrel[..., 1])

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        """Advance one decision step in ``substeps`` Pymunk steps."""
        cx, cy = self._current
        goal = _goal(self._state, cmd_heading, self.heading)
        for _ in range(self.params.substeps):
            _control(
                self._state, goal, cmd_speed, self._dt, self._mass[:, 0], self._moment[:, 0],
                self._thrust[:, 0], self._torque[:, 0], self._rate[:, 0], self._alpha[:, 0],
                self._lag_keep[:, 0], self._drag, self._slip, cx, cy, self._force,
            )  # fmt: skip
            pb.set_space_bodies(self.space, _WRITE, self._wbuf)
            self.space.step(self._dt)
            self._read()
        self._publish()


@T.jit
def _goal(st, cmd_h, heading):
    """The commanded heading in the bodies' unwrapped angles. The way round is chosen once per
    decision, from the heading the sensors report, with the model's own wrap: a command almost
    straight behind then turns the same way in both worlds (per sub-step, rounding could flip it)."""
    out = np.empty(cmd_h.shape)
    for a in range(cmd_h.shape[0]):
        for i in range(cmd_h.shape[1]):
            out[a, i] = st[a, i, 0] + T.wrap(cmd_h[a, i] - heading[a, i])
    return out


@T.jit
def _control(st, goal, cmd_s, dt, mass, moment, thrust, torque, rate, alpha, lag_keep, drag, slip, cx, cy, out):
    """Forces and torques for one sub-step, from the bodies' state (2, N, 6).

    Chipmunk moves positions with the velocity from before the sub-step, so the forces are
    computed in the frame of the heading at the middle of the sub-step the new velocity acts in. Speed is driven
    toward the command as a first-order lag, sideways velocity is removed by a grip force (less
    of it with lateral slip), drag acts on the water-relative velocity; all within the limits.
    """
    inv_dt = 1.0 / dt
    for a in range(2):
        k_thrust = mass[a] * (1.0 - lag_keep[a]) * inv_dt
        k_grip = -mass[a] * (1.0 - slip) * inv_dt
        k_drag = -mass[a] * (1.0 - drag) * inv_dt
        two_alpha = 2.0 * alpha[a]
        for i in range(st.shape[1]):
            ang, vx, vy, om = st[a, i, 0], st[a, i, 3] - cx, st[a, i, 4] - cy, st[a, i, 5]
            ahead = ang + om * dt  # the angle after this sub-step (body angles are not wrapped)
            err = goal[a, i] - ahead
            mag = min(rate[a], abs(err) * inv_dt, np.sqrt(two_alpha * abs(err)))
            tq = min(max(moment[a] * (np.copysign(mag, err) - om) * inv_dt, -torque[a]), torque[a])
            mid = ahead + 0.5 * (om + tq / moment[a] * dt) * dt  # mid-way through the next sub-step
            c, s = np.cos(mid), np.sin(mid)
            fwd = vx * c + vy * s
            lat = vy * c - vx * s
            f = min(max(k_thrust * (cmd_s[a, i] - fwd), -thrust[a]), thrust[a])
            grip = k_grip * lat
            out[a, i, 0] = f * c - grip * s + k_drag * vx
            out[a, i, 1] = f * s + grip * c + k_drag * vy
            out[a, i, 2] = tq
