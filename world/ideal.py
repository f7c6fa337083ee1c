"""The ideal vehicle (``world.physics.vehicle: ideal``): a controller that realises the kinematic model's own
first-order speed lag, sideways grip, drag and turn-rate clamp through forces, for comparison with the
boat. With thrust and torque that never bind, the calibrated model reproduces it exactly: a gap that the
catalogue closes by construction, kept as the reference the boat's gap is measured against.
"""

from __future__ import annotations

import numpy as np

from .params import IdealPair
from .task import jit

# Columns of the per-agent parameter table the kernels read.
I_MASS, I_MOMENT, I_THRUST, I_TORQUE, I_RATE, I_ALPHA, I_LAG = range(7)


def table(pair: IdealPair, dt: float) -> np.ndarray:
    """(2, 7) per-agent constants, in the ``I_*`` columns."""
    rows = []
    for b in (pair.tracker, pair.target):
        tau = b.speed_time_constant
        lag_keep = float(np.exp(-dt / tau)) if tau > 0 else 0.0
        rows.append([b.mass, b.moment, b.max_thrust, b.max_torque, np.deg2rad(b.max_turn_rate_deg), b.max_torque / b.moment,
                     lag_keep])  # fmt: skip
    return np.array(rows)


@jit
def turn_one(ang, om, goal, dt, moment, torque, rate, alpha):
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


@jit
def push_one(c, s, vx, vy, cmd_s, dt, mass, thrust, lag_keep, drag, slip):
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


@jit
def frames(st, goal, dt, p, out, mid):
    """First pass of a sub-step: every body's torque into ``out[..., 2]`` and the angle its forces act at (mid-way
    through the sub-step the torque acts in) into ``mid[..., 0]``."""
    for a in range(2):
        for i in range(st.shape[1]):
            out[a, i, 2], mid[a, i, 0] = turn_one(st[a, i, 0], st[a, i, 5], goal[a, i], dt, p[a, I_MOMENT], p[a, I_TORQUE],
                                                  p[a, I_RATE], p[a, I_ALPHA])  # fmt: skip


@jit
def forces(st, cmd_s, dt, p, drag, slip, flow, out, mid):
    """Last pass: every body's force from its frame's (cos, sin) in ``mid[..., 1:3]`` and its velocity relative to
    the water ``flow`` (2, N, 2). Columns 3 and 4 of ``out`` are the thrust along the heading and the torque (this
    vehicle has no rudder), for the recordings."""
    for a in range(2):
        for i in range(st.shape[1]):
            c, s = mid[a, i, 1], mid[a, i, 2]
            vx, vy = st[a, i, 3] - flow[a, i, 0], st[a, i, 4] - flow[a, i, 1]
            out[a, i, 0], out[a, i, 1] = push_one(c, s, vx, vy, cmd_s[a, i], dt, p[a, I_MASS], p[a, I_THRUST], p[a, I_LAG],
                                                  drag, slip)  # fmt: skip
            out[a, i, 3] = out[a, i, 0] * c + out[a, i, 1] * s
            out[a, i, 4] = out[a, i, 2]
