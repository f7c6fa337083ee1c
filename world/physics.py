"""The physics world (Pymunk): the operational environment, and the ground truth of the task.

Both agents are rigid bodies with mass and moment, moved by forces. The default vehicle is a boat
(``world.boat``: thrust with force and power limits, hull drag, a rudder that needs way, an autopilot);
``vehicle: ideal`` keeps the controller that realises the kinematic model's lag and clamps
(``world.ideal``), for comparison. Effects are physics: a current is a flow field the hydrodynamic forces
act in, drag is extra hull drag, lateral slip is less keel; obstacles (``world.obstacles``) are static
shapes the bodies collide with and that block the sensors. All episodes of a batch share one
``pymunk.Space``; agents of different episodes never touch. A decision's sub-steps run in one compiled call
that writes the forces into Chipmunk's bodies and calls ``cpSpaceStep`` itself (``world.chipmunk``); where
that layout is not confirmed, body state moves to and from numpy through ``pymunk.batch`` once per
sub-step, with the same results (a test holds the two equal, obstacles and contacts included).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk
import pymunk.batch as pb

from . import boat as B
from . import chipmunk as CP
from . import ideal as I
from . import obstacles as O
from . import task as T
from .effects import drag_keep, slip_keep
from .flow import field_args, flow_at, flow_into
from .params import PhysicsParams

_READ = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_WRITE = pb.BodyFields.FORCE | pb.BodyFields.TORQUE


def physics_path() -> str:
    """Which way the sub-steps reach Chipmunk here: ``direct`` (compiled, into its bodies) or ``batch``."""
    return "direct" if CP.layout() is not None else "batch"


class Forces(NamedTuple):
    """What a sub-step's forces are computed from and into: the sub-step, the vehicles' parameter table and drag
    factors, the water (a flow field's parameters, whether it is uniform), whether the vehicle is the ideal preset
    (its controller) or the boat, each episode's origin in the space, the output (force, torque, actuators per
    body), the controllers' scratch and the water's velocity at each body."""

    dt: float
    p: np.ndarray
    k1: float
    k2: float
    flow_f: np.ndarray
    uniform: bool
    ideal: bool
    origin: np.ndarray
    out: np.ndarray
    mid: np.ndarray
    flow: np.ndarray


class PhysicsWorld:
    """Steps a batch of episodes in one space; state arrays are (agent, episode, ...)."""

    def __init__(self, params: PhysicsParams = PhysicsParams(), direct: bool = True) -> None:  # noqa: B008 (frozen)
        """``direct=False`` keeps every sub-step on ``pymunk.batch`` (the reference the direct path is held to)."""
        self.params = params
        self._want_direct = direct
        self.effects = params.effects
        self.path = "direct" if direct else "batch"
        self._dt = 1.0 / params.substeps
        fx = params.effects
        self._flow_f = field_args(fx.current)
        self._uniform = fx.current is None or fx.current.uniform
        if params.vehicle == "ideal":
            self._table = I.table(params.ideal, self._dt)
            self._k1, self._k2 = drag_keep(fx, self._dt), slip_keep(fx, self._dt)
            self._masses = [(b.mass, b.moment) for b in (params.ideal.tracker, params.ideal.target)]
        else:
            self._table = B.table(params.boat)
            coef = 0.0 if fx.drag is None else fx.drag.coefficient
            # extra hull drag per unit speed: a force of mass x -ln(1 - c) per unit speed (per agent: x mass)
            self._k1 = -math.log1p(-coef)
            self._k2 = 1.0 - (0.0 if fx.lateral_slip is None else fx.lateral_slip.slip)
            self._masses = [(b.mass, b.moment) for b in (params.boat.tracker, params.boat.target)]
        self.occlusion = params.obstacles.any

    # --- building and resetting -------------------------------------------------------------------------

    def reset(self, placement: T.Placement) -> None:
        n = placement.pos.shape[1]
        if getattr(self, "_n", None) != n:
            self._build(n)
        pos = placement.pos
        if self.occlusion:
            pos = pos + O.clear_offsets(self._probe, self.params.obstacles, pos)[None]
        h, v = placement.heading, placement.speed
        full = np.zeros((self._listed, 6))  # the static body, if listed, keeps its zeros
        init = full[: 2 * n].reshape(2, n, 6)
        init[..., 0] = h
        init[..., 1:3] = pos + self._origin[None]
        flow = flow_at(self._flow_f, pos)
        init[..., 3] = v * np.cos(h) + flow[..., 0]
        init[..., 4] = v * np.sin(h) + flow[..., 1]
        buf = pb.Buffer()
        buf.set_float_buf(full)
        pb.set_space_bodies(self.space, _READ, buf)
        self._read()
        if self._direct is not None:
            self._state = self._state.copy()  # the direct path writes the state in place
            if self._direct[4]:  # the first sub-step's frames; every later one reads Chipmunk's transforms
                _frames(self._state, self._mid)
        self._out[:] = 0.0
        self._publish()

    def _build(self, n: int) -> None:
        """One space per batch size, reused across resets (building bodies is the slow part)."""
        self._n = n
        self.space = pymunk.Space()
        bodies = [pymunk.Body(m, i) for m, i in self._masses for _ in range(n)]
        self.space.add(*bodies)
        self._origin = np.zeros((n, 2))  # where each episode sits in the space
        if self.occlusion:
            obs = self.params.obstacles
            self._probe = pymunk.Space()  # one copy of the obstacles, for placement and the line of sight
            O.add_to(self._probe, obs)
            side = int(np.ceil(np.sqrt(n)))
            gap = O.spacing(obs)
            self._origin = np.stack([np.arange(n) % side, np.arange(n) // side], axis=1) * gap
            for o in self._origin:
                O.add_to(self.space, obs, (float(o[0]), float(o[1])))
            self.space.add(*[O.agent_shape(b, obs) for b in bodies])
        self._bodies = bodies  # the addresses below are valid while the bodies live
        self._direct = self._direct_access(bodies) if self._want_direct else None
        self.path = "direct" if self._direct is not None else "batch"
        self._rbuf = pb.Buffer()
        self._out = np.zeros((2, n, 5))  # fx, fy, torque, thrust, rudder
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        self._listed = len(ids.int_buf()) // 8  # what pymunk.batch lists: the agents, then the static body if it has shapes
        self._all = np.zeros((self._listed, 3))
        self._force = self._all[: 2 * n].reshape(2, n, 3)
        self._mid = np.zeros((2, n, 3))  # the controllers' scratch
        self._flow = np.zeros((2, n, 2))
        self._flow[:] = self._flow_f[:2]  # a uniform current, once; a field is evaluated every sub-step
        self._wbuf = pb.Buffer()

    def _direct_access(self, bodies: list[pymunk.Body]) -> tuple[int, int, np.ndarray, np.ndarray, bool] | None:
        """(space, cpSpaceStep, body addresses, field offsets, whether a sub-step may read its frame from the
        bodies' transforms) for ``_move_direct``, or ``None`` for the batch path.

        The batch path's order is the space's iteration order; the direct path must see the same."""
        lay = CP.layout()
        if lay is None or self.space.sleep_time_threshold != float("inf") or self.space.threaded:
            return None  # sleeping bodies would need Chipmunk's activation, which only the setters do
        ids = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, ids)
        if np.frombuffer(ids.int_buf(), dtype=np.uint64).tolist()[: len(bodies)] != [b.id for b in bodies]:
            return None  # the static body (obstacles) comes after the agents; nothing moves it
        addr = np.array([CP.address(b._body) for b in bodies], dtype=np.int64).reshape(2, -1)
        offsets = np.array([lay.transform, lay.v, lay.f, lay.a, lay.w, lay.t], dtype=np.int64)
        framed = self.params.vehicle == "boat" and CP.rotation_kept()  # the boat's frame is its angle's (cos, sin)
        return CP.address(self.space._space), lay.step, addr, offsets, framed

    def _read(self) -> None:
        self._rbuf.clear()
        pb.get_space_bodies(self.space, _READ, self._rbuf)
        self._state = np.frombuffer(self._rbuf.float_buf(), dtype=np.float64)[: 12 * self._n].reshape(2, self._n, 6)

    def _publish(self) -> None:
        self.heading, self.turn_rate, self.pos, self.vel, self.speed, self.actuators = _published(
            self._state, self._origin, self._flow_f, self._uniform, self._flow, self._out
        )

    # --- what the episode loop asks -----------------------------------------------------------------------

    def occluded(self) -> np.ndarray | None:
        """Per episode, whether an obstacle blocks the tracker's line of sight to the target (``None``: none can)."""
        if not self.occlusion:
            return None
        return O.occluded(self._probe, self.params.obstacles, self.pos[T.TRACKER], self.pos[T.TARGET])

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        """Advance one decision step in ``substeps`` Pymunk steps."""
        goal = _goal(self._state, cmd_heading, self.heading)
        ideal = self.params.vehicle == "ideal"
        forces = Forces(self._dt, self._table, self._k1, self._k2, self._flow_f, self._uniform, ideal, self._origin,
                        self._out, self._mid, self._flow)  # fmt: skip
        if self._direct is not None:
            space, step, bodies, offsets, framed = self._direct
            _move_direct(space, step, bodies, offsets, self._state, goal, cmd_speed, self.params.substeps, forces, framed)
        else:
            for _ in range(self.params.substeps):
                _substep_forces(self._state, goal, cmd_speed, forces, False)
                self._force[:] = self._out[..., :3]
                self._wbuf.clear()
                self._wbuf.set_float_buf(self._all)
                pb.set_space_bodies(self.space, _WRITE, self._wbuf)
                self.space.step(self._dt)
                self._read()
        self._publish()


@T.jit
def _published(st, origin, flow_f, uniform, flow, out):
    """What ``_publish`` shows, in one pass over the state (2, N, 6): heading (wrapped), turn rate, position (less the
    episode's origin), ground velocity, speed through the water and the actuators. ``flow`` (2, N, 2) holds a
    uniform current at every body; a field is evaluated into it here first, as a sub-step does."""
    if not uniform:
        flow_into(flow_f, st, origin, flow)
    n = st.shape[1]
    heading, turn_rate, speed = np.empty((2, n)), np.empty((2, n)), np.empty((2, n))
    pos, vel, act = np.empty((2, n, 2)), np.empty((2, n, 2)), np.empty((2, n, 2))
    for a in range(2):
        for i in range(n):
            heading[a, i] = T.wrap_round(st[a, i, 0])
            turn_rate[a, i] = st[a, i, 5]
            pos[a, i, 0], pos[a, i, 1] = st[a, i, 1] - origin[i, 0], st[a, i, 2] - origin[i, 1]
            vel[a, i, 0], vel[a, i, 1] = st[a, i, 3], st[a, i, 4]
            speed[a, i] = np.hypot(st[a, i, 3] - flow[a, i, 0], st[a, i, 4] - flow[a, i, 1])
            act[a, i, 0], act[a, i, 1] = out[a, i, 3], out[a, i, 4]
    return heading, turn_rate, pos, vel, speed, act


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
def _substep_forces(st, goal, cmd_s, forces, framed):
    """Every body's force, torque and actuators for one sub-step into ``forces.out``, from the state and the water.

    In three passes over all bodies (the vehicle's frame angle, then every frame's cos and sin, then the forces),
    so the sine and cosine calls do not wait on each body's chain of dependent steps. A uniform ``flow`` is
    filled once per batch; a field is evaluated at every body here. ``framed``: the boat's frames are in ``mid``
    already (``_move_direct`` read them from Chipmunk's transforms)."""
    dt, p, k1, k2, flow_f, uniform, ideal, origin, out, mid, flow = forces
    framed = framed and not ideal  # only the boat's frame is its angle's
    if not uniform:
        flow_into(flow_f, st, origin, flow)
    if ideal:
        I.frames(st, goal, dt, p, out, mid)
        _cos_sin(mid)
    elif not framed:
        _frames(st, mid)
    if ideal:
        I.forces(st, cmd_s, dt, p, k1, k2, flow, out, mid)
    else:
        B.forces(st, goal, cmd_s, dt, p, k1, k2, flow, out, mid)


@T.jit
def _frames(st, mid):
    """The boat's frames at the state (2, N, 6): its angle in ``mid[..., 0]``, their cos and sin in ``mid[..., 1:3]``."""
    B.frames(st, mid)
    _cos_sin(mid)


@T.jit
def _cos_sin(mid):
    """Every frame's cos and sin, from its angle, in a pass of their own (no wait on a body's chain of steps)."""
    for a in range(2):
        for i in range(mid.shape[1]):
            mid[a, i, 1], mid[a, i, 2] = CP.cos_sin(mid[a, i, 0])


@T.jit
def _move_direct(space, step, bodies, off, st, goal, cmd_s, substeps, forces, framed):
    """``substeps`` sub-steps in one call: forces into the bodies, ``cpSpaceStep``, state back out. With ``framed``
    (the boat, where ``rotation_kept``), every sub-step's frame is in ``mid`` already: the reset computed the
    first, and each sub-step reads the next from the body's transform, which Chipmunk has just set from the
    same angle with the same cosine and sine.

    ``bodies`` (2, N) are ``cpBody`` addresses in the space's own order; ``off`` is (transform, v, f, a, w, t).
    Each field is read as Pymunk's getters read it (``chipmunk.position`` for the position)."""
    tr, v, f, a_, w, t = off[0], off[1], off[2], off[3], off[4], off[5]
    dt, out = forces.dt, forces.out
    mid = forces.mid
    for _ in range(substeps):
        _substep_forces(st, goal, cmd_s, forces, framed)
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
                if framed:  # the next sub-step's frame (the boat reads no angle from mid)
                    mid[a, i, 1], mid[a, i, 2] = CP.load(b + tr), CP.load(b + tr + 8)
