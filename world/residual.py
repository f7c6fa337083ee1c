"""A residual extension of the kinematic model: a few terms per variable that correct each step.

What the diagnosis discovers beyond the catalogue (``monitor.discovery``) is a formula, per agent and
variable, of what the model misses in one step; ``world.model.residual`` adds it back at every step. The
terms are the discovery's library, defined once here: :func:`features_one` computes them for the model's
step and for the diagnosis's regression alike. Each variable lives in its own frame: position corrections
in the world frame (a current is a constant there), heading corrections in distance units (the heading's
change times the speed), speed corrections in speed.
"""

from __future__ import annotations

import numpy as np

from .residual_terms import (
    WIDTH,
)
from .task import jit, wrap


@jit
def features_one(vx: float, vy: float, hd: float, cmd_h: float, cmd_s: float, turn_prev: float, v_cmd_prev: float,
                 out: np.ndarray) -> None:  # fmt: skip
    """The library's terms for one agent at the start of a step, into ``out`` (4 x WIDTH, variable-major), all but
    the ones the step's own turn makes (:func:`swing_one`). ``turn_prev`` and ``v_cmd_prev`` are the turn (from
    the heading it started from) and the speed of a command given before (as far back as the agent's ``lag``): a
    command that acts late turns the body from where it is now by the turn asked then, at the speed asked then."""
    v = np.sqrt(vx * vx + vy * vy)
    c, s = np.cos(hd), np.sin(hd)
    lat = -vx * s + vy * c
    turn = wrap(cmd_h - hd)
    hp = hd + turn_prev
    cc, cs = np.cos(cmd_h), np.sin(cmd_h)
    x, y, h, sp = 0, WIDTH, 2 * WIDTH, 3 * WIDTH
    out[:] = 0.0
    out[x], out[x + 1], out[x + 2], out[x + 3] = 1.0, vx, vx * v, -lat * s
    out[x + 4], out[x + 5] = cmd_s * cc, v_cmd_prev * np.cos(hp)
    out[y], out[y + 1], out[y + 2], out[y + 3] = 1.0, vy, vy * v, lat * c
    out[y + 4], out[y + 5] = cmd_s * cs, v_cmd_prev * np.sin(hp)
    out[h], out[h + 1], out[h + 2], out[h + 3], out[h + 4] = 1.0, v, v * turn, v * turn_prev, v * turn * abs(turn)
    out[sp], out[sp + 1], out[sp + 2], out[sp + 3], out[sp + 4] = 1.0, v, v * v, cmd_s, v_cmd_prev


@jit
def swing_one(vx: float, vy: float, hd: float, turned: float, out: np.ndarray) -> None:
    """The ``swing`` terms into ``out``: the speed the step starts with times the turn the model made in it
    (``turned``), across the heading it starts with, in the world frame. Known only once the model has moved."""
    v = np.sqrt(vx * vx + vy * vy)
    out[6], out[WIDTH + 6] = -v * turned * np.sin(hd), v * turned * np.cos(hd)


@jit
def features_into(vx, vy, hd, cmd_h, cmd_s, turn_prev, v_cmd_prev, turned, out):
    """:func:`features_one` and :func:`swing_one` over flat arrays: ``out`` is (n, 4 x WIDTH)."""
    for i in range(vx.shape[0]):
        features_one(vx[i], vy[i], hd[i], cmd_h[i], cmd_s[i], turn_prev[i], v_cmd_prev[i], out[i])
        swing_one(vx[i], vy[i], hd[i], turned[i], out[i])


@jit
def correct_one(w, f, px, py, hd, vx, vy):
    """The step's corrections ``w`` x ``f`` (features from its start) added to the state it ends in: position,
    then speed (along the velocity), then heading (the velocity turns with it). Returns (x, y, heading, vx, vy)."""
    dx, dy, dh, ds = 0.0, 0.0, 0.0, 0.0
    for j in range(WIDTH):
        dx += w[j] * f[j]
        dy += w[WIDTH + j] * f[WIDTH + j]
        dh += w[2 * WIDTH + j] * f[2 * WIDTH + j]
        ds += w[3 * WIDTH + j] * f[3 * WIDTH + j]
    px += dx
    py += dy
    v = np.sqrt(vx * vx + vy * vy)
    if v > 1e-9:
        k = max(v + ds, 0.0) / v
        vx, vy = vx * k, vy * k
    else:
        vx, vy = max(ds, 0.0) * np.cos(hd), max(ds, 0.0) * np.sin(hd)
    v = np.sqrt(vx * vx + vy * vy)
    if v > 1.0:  # the heading's correction is in distance units: a body at rest has none
        a = dh / v
        ca, sa = np.cos(a), np.sin(a)
        hd = wrap(hd + a)
        vx, vy = vx * ca - vy * sa, vx * sa + vy * ca
    return px, py, hd, vx, vy
