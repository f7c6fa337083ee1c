"""The physics world (Pymunk): the operational environment, and the ground truth of the task.

Both agents are rigid bodies with mass and moment, driven by thrust, a sideways grip force and
torque, each bounded; so speed follows a command with lag and the turn rate is limited. All
episodes of a batch share one ``pymunk.Space`` (bodies have no shapes, so nothing collides). A
decision's sub-steps run in one compiled call that writes the forces into Chipmunk's bodies and calls
``cpSpaceStep`` itself (``world.chipmunk``); where that layout is not confirmed, body state moves to
and from numpy through ``pymunk.batch`` once per sub-step, with the same results.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymunk
import pymunk.batch as pb

from . import chipmunk as CP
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

    def __init__(self, params: PhysicsParams = PhysicsParams(), direct: bool = True) -> None:
        """``direct=False`` keeps every sub-step on ``pymunk.batch`` (the reference the direct path is held to)."""
        self.params = params
        self._want_direct = direct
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
        if self._direct is not None:
            self._state = self._state.copy()  # the direct path writes the state in place
        self._publish()

    def _build(self, n: int) -> None:
        """One space per batch size, reused across resets (building bodies is the slow part)."""
        self._n = n
        self.space = pymunk.Space()
        bodies = [pymunk.Body(bp.mass, bp.moment) for bp in (self.params.tracker, self.params.target) for _ in range(n)]
        self.space.add(*bodies)
        self._bodies = bodies  # the addresses below are valid while the bodies live
        self._direct = self._direct_access(bodies) if self._want_direct else None
        self._rbuf = pb.Buffer()
        self._force = np.zeros((2, n, 3))
        self._mid = np.zeros((2, n, 3))  # the controller's scratch: heading mid-sub-step, its cos and sin
        self._wbuf = pb.Buffer()
        self._wbuf.set_float_buf(self._force)

    def _direct_access(self, bodies: list[pymunk.Body]) -> tuple[int, int, np.ndarray, np.ndarray] | None:
        """(space, cpSpaceStep, body addresses, field offsets) for ``_move_direct``, or ``None`` for the batch path.

        The batch path's order is the space's iteration order; the direct path must see the same."""
        lay = CP.layout()
        if lay is None or self.space.sleep_time_threshold != float("inf") or self.space.threaded:
            return None  # sleeping bodies would need Chipmunk's activation, which only the setters do
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        if np.frombuffer(ids.int_buf(), dtype=np.uint64).tolist() != [b.id for b in bodies]:
            return None
        addr = np.array([CP.address(b._body) for b in bodies], dtype=np.int64).reshape(2, -1)
        offsets = np.array([lay.transform, lay.v, lay.f, lay.a, lay.w, lay.t], dtype=np.int64)
        return CP.address(self.space._space), lay.step, addr, offsets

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
        limits = (
            self._mass[:, 0], self._moment[:, 0], self._thrust[:, 0], self._torque[:, 0], self._rate[:, 0],
            self._alpha[:, 0], self._lag_keep[:, 0], self._drag, self._slip, cx, cy,
        )  # fmt: skip
        if self._direct is not None:
            space, step, bodies, offsets = self._direct
            _move_direct(space, step, bodies, offsets, self._state, goal, cmd_speed, self.params.substeps, self._dt,
                         *limits, self._force, self._mid)  # fmt: skip
        else:
            for _ in range(self.params.substeps):
                _control(self._state, goal, cmd_speed, self._dt, *limits, self._force, self._mid)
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
def _turn_one(ang, om, goal, dt, moment, torque, rate, alpha):
    """Torque on one body for one sub-step, and its heading mid-way through the sub-step the torque acts in.

    The turn rate is driven toward the goal angle as fast as the torque allows, and no faster than the rate
    limit or than a stop at the goal allows. Chipmunk moves positions with the velocity from before the
    sub-step, so the forces act in the frame of the heading at the middle of the next sub-step.
    """
    inv_dt = 1.0 / dt
    ahead = ang + om * dt  # the angle after this sub-step (body angles are not wrapped)
    err = goal - ahead
    mag = min(rate, abs(err) * inv_dt, np.sqrt(2.0 * alpha * abs(err)))
    tq = min(max(moment * (np.copysign(mag, err) - om) * inv_dt, -torque), torque)
    return tq, ahead + 0.5 * (om + tq / moment * dt) * dt


@T.jit
def _push_one(c, s, vx, vy, cmd_s, dt, mass, thrust, lag_keep, drag, slip):
    """Force (x, y) on one body heading (cos, sin) = (c, s), from its water-relative velocity: speed is driven
    toward the command as a first-order lag, sideways velocity is removed by a grip force (less of it with
    lateral slip), drag acts on the water-relative velocity; thrust within its limit."""
    inv_dt = 1.0 / dt
    fwd = vx * c + vy * s
    lat = vy * c - vx * s
    f = min(max(mass * (1.0 - lag_keep) * inv_dt * (cmd_s - fwd), -thrust), thrust)
    grip = -mass * (1.0 - slip) * inv_dt * lat
    k_drag = -mass * (1.0 - drag) * inv_dt
    return f * c - grip * s + k_drag * vx, f * s + grip * c + k_drag * vy


@T.jit
def _control(st, goal, cmd_s, dt, mass, moment, thrust, torque, rate, alpha, lag_keep, drag, slip, cx, cy, out, mid):
    """Forces and torques ``out`` (2, N, 3) for one sub-step of every body, from their state (2, N, 6).

    In three passes (torques, then the headings' cos and sin, then forces): the same arithmetic as one pass,
    so the sine and cosine calls do not wait on each body's chain of dependent steps. ``mid`` is scratch."""
    for a in range(2):
        for i in range(st.shape[1]):
            out[a, i, 2], mid[a, i, 0] = _turn_one(st[a, i, 0], st[a, i, 5], goal[a, i], dt, moment[a], torque[a],
                                                   rate[a], alpha[a])  # fmt: skip
    for a in range(2):
        for i in range(st.shape[1]):
            mid[a, i, 1] = np.cos(mid[a, i, 0])
            mid[a, i, 2] = np.sin(mid[a, i, 0])
    for a in range(2):
        for i in range(st.shape[1]):
            out[a, i, 0], out[a, i, 1] = _push_one(mid[a, i, 1], mid[a, i, 2], st[a, i, 3] - cx, st[a, i, 4] - cy,
                                                   cmd_s[a, i], dt, mass[a], thrust[a], lag_keep[a], drag, slip)  # fmt: skip


@T.jit
def _move_direct(space, step, bodies, off, st, goal, cmd_s, substeps, dt, mass, moment, thrust, torque, rate, alpha,
                 lag_keep, drag, slip, cx, cy, out, mid):  # fmt: skip
    """``substeps`` sub-steps in one call: forces into the bodies, ``cpSpaceStep``, state back out.

    ``bodies`` (2, N) are ``cpBody`` addresses in the space's own order; ``off`` is (transform, v, f, a, w, t).
    Each field is read as Pymunk's getters read it (``chipmunk.position`` for the position)."""
    tr, v, f, a_, w, t = off[0], off[1], off[2], off[3], off[4], off[5]
    for _ in range(substeps):
        _control(st, goal, cmd_s, dt, mass, moment, thrust, torque, rate, alpha, lag_keep, drag, slip, cx, cy, out, mid)
        for a in range(2):
            for i in range(st.shape[1]):
                b = bodies[a, i]
                CP.store(b + f, out[a, i, 0])
                CP.store(b + f + 8, out[a, i, 1])
                CP.store(b + t, out[a, i, 2])
        CP.space_step(step, space, dt)
        for a in range(2):
            for i in range(st.shape[1]):
                b = bodies[a, i]
                st[a, i, 0] = CP.load(b + a_)
                st[a, i, 1] = CP.position(CP.load(b + tr), CP.load(b + tr + 16), CP.load(b + tr + 32))
                st[a, i, 2] = CP.position(CP.load(b + tr + 8), CP.load(b + tr + 24), CP.load(b + tr + 40))
                st[a, i, 3] = CP.load(b + v)
                st[a, i, 4] = CP.load(b + v + 8)
                st[a, i, 5] = CP.load(b + w)
