"""The boat (``world.physics.vehicle: boat``, the default): a vehicle made of forces.

Propulsion is thrust along the heading, bounded by a force and a power limit (thrust x speed <= P) and
weaker in reverse. The hull feels drag on its water-relative velocity: surge drag linear plus quadratic,
a much larger sway drag (the keel), also quadratic, so hard turns at speed skid, and yaw damping. A rudder
makes a torque that grows with the forward speed through the water, within a rudder angle, so a boat at
rest cannot turn in place. A low-level autopilot turns the decision maker's (heading, speed) command into
thrust and rudder within their limits: a speed loop (the clean hull's drag at the commanded speed plus a
proportional term) and a heading loop (proportional-derivative, scheduled on the forward speed). Top
speed, the speed step response, the turn rate and the turning circle all follow from these forces; none of
them is set, and none is a form of the kinematic model's catalogue.
"""

from __future__ import annotations

import numpy as np

from .borrowed import borrowed
from .params import BoatPair
from .task import inline, jit

# Columns of the per-agent parameter table the kernels read.
(B_MASS, B_MOMENT, B_THRUST, B_POWER, B_REVERSE, B_SURGE1, B_SURGE2, B_SWAY1, B_SWAY2, B_YAW1, B_YAW2, B_RUDDER,
 B_RUDDER_MAX, B_KV, B_KH, B_KR) = range(16)  # fmt: skip


def table(pair: BoatPair) -> np.ndarray:
    """(2, 16) per-agent constants, in the ``B_*`` columns."""
    row = lambda b: [b.mass, b.moment, b.max_thrust, b.max_power, b.reverse, b.surge_linear, b.surge_quadratic,
                     b.sway_linear, b.sway_quadratic, b.yaw_linear, b.yaw_quadratic, b.rudder_gain,
                     np.deg2rad(b.max_rudder_deg), b.speed_gain, b.heading_gain, b.rate_gain]  # fmt: skip
    return np.array([row(pair.tracker), row(pair.target)], dtype=float)


@inline
def damp(vel, k1, k2, inertia, dt):
    """A drag force on ``vel`` (linear plus quadratic), at most what stops that motion within one sub-step:
    drag never reverses a motion, which keeps stiff hulls stable at any sub-step."""
    f = (k1 + k2 * abs(vel)) * vel
    cap = inertia * abs(vel) / dt
    return -min(max(f, -cap), cap)


@inline
def thrust_one(p, u, cmd_s):
    """The autopilot's thrust for forward water speed ``u``, within the force, power and reverse limits."""
    want = p[B_SURGE1] * cmd_s + p[B_SURGE2] * cmd_s * abs(cmd_s) + p[B_MASS] * p[B_KV] * (cmd_s - u)
    hi, lo = p[B_THRUST], -p[B_REVERSE] * p[B_THRUST]
    if u > 0.0:
        hi = min(hi, p[B_POWER] / u)
    elif u < 0.0:
        lo = max(lo, p[B_REVERSE] * p[B_POWER] / u)
    return min(max(want, lo), hi)


@inline
def rudder_one(p, ang, w, goal, u):
    """The autopilot's rudder angle and the torque it makes: a PD heading loop asks for a torque, the rudder
    gives it as far as its angle and the flow past it (``u``) allow."""
    want = p[B_MOMENT] * (p[B_KH] * (goal - ang) - p[B_KR] * w)
    auth = p[B_RUDDER] * u
    lim = p[B_RUDDER_MAX]
    if abs(auth) > 1e-12:
        delta = min(max(want / auth, -lim), lim)
    else:
        delta = np.copysign(lim, want)
    return delta, auth * delta


@inline
def force_one(p, ang, w, vx, vy, c, s, goal, cmd_s, extra, sway_keep, dt):
    """Force (x, y), torque, thrust and rudder angle of one boat heading (c, s) with water-relative velocity
    (vx, vy). ``extra`` is added hull drag per unit speed (the drag effect), ``sway_keep`` the share of the
    keel's grip left (the lateral-slip effect)."""
    u = vx * c + vy * s
    v = vy * c - vx * s
    thrust = thrust_one(p, u, cmd_s)
    delta, rudder = rudder_one(p, ang, w, goal, u)
    fu = thrust + damp(u, p[B_SURGE1] + extra, p[B_SURGE2], p[B_MASS], dt)
    fv = damp(v, p[B_SWAY1] * sway_keep + extra, p[B_SWAY2] * sway_keep, p[B_MASS], dt)
    tq = rudder + damp(w, p[B_YAW1], p[B_YAW2], p[B_MOMENT], dt)
    return fu * c - fv * s, fu * s + fv * c, tq, thrust, delta


@jit
def frames(st, mid):
    """First pass of a sub-step: the boat's forces act in the frame of its heading at the sub-step's start."""
    for a in range(2):
        for i in range(st.shape[1]):
            mid[a, i, 0] = st[a, i, 0]


@jit
def forces(st, goal, cmd_s, dt, p, extra, sway_keep, flow, out, mid):
    """Last pass: forces ``out`` (2, N, 5: fx, fy, torque, thrust, rudder) of every boat, from its state (2, N, 6),
    its frame's (cos, sin) in ``mid[..., 1:3]`` and the water's velocity ``flow`` (2, N, 2) at it."""
    for a in range(2):
        pa = borrowed(p[a])  # one view per agent: a view per body would cost its reference counts on every call
        for i in range(st.shape[1]):
            out[a, i, 0], out[a, i, 1], out[a, i, 2], out[a, i, 3], out[a, i, 4] = force_one(
                pa, st[a, i, 0], st[a, i, 5], st[a, i, 3] - flow[a, i, 0], st[a, i, 4] - flow[a, i, 1], mid[a, i, 1],
                mid[a, i, 2], goal[a, i], cmd_s[a, i], extra, sway_keep, dt,
            )  # fmt: skip
