"""The water's velocity field (the ``current`` effect in the physics world): uniform, plus an optional shear
and a Rankine vortex. The hydrodynamic forces act on each body's velocity relative to it."""

from __future__ import annotations

import numpy as np

from .effects import Current
from .task import jit


def field_args(current: Current | None) -> np.ndarray:
    """(cx, cy, shear, vortex speed, vortex radius, vortex x, vortex y) for :func:`flow_into`."""
    if current is None:
        return np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    (cx, cy), (ox, oy) = current.velocity, current.vortex_center
    return np.array([cx, cy, current.shear, current.vortex_speed, current.vortex_radius, ox, oy], dtype=float)


@jit
def flow_one(f, x, y):
    """The water's velocity at (x, y): uniform (f[0], f[1]); shear adds f[2] * y to x; a vortex of speed f[3] at
    radius f[4] about (f[5], f[6]) turns counter-clockwise, as a solid core inside that radius and 1/r outside."""
    vx, vy = f[0] + f[2] * y, f[1]
    if f[3] != 0.0:
        dx, dy = x - f[5], y - f[6]
        r = np.sqrt(dx * dx + dy * dy)
        if r > 0.0:
            k = f[3] * (r / f[4] if r < f[4] else f[4] / r) / r
            vx -= k * dy
            vy += k * dx
    return vx, vy


@jit
def flow_into(f, st, origin, out):
    """The water's velocity at every body of the state (2, N, 6) into ``out`` (2, N, 2); episode ``i``'s field is
    centred on ``origin[i]`` (where it sits in a shared space)."""
    for a in range(st.shape[0]):
        for i in range(st.shape[1]):
            out[a, i, 0], out[a, i, 1] = flow_one(f, st[a, i, 1] - origin[i, 0], st[a, i, 2] - origin[i, 1])


def flow_at(f: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The water's velocity at positions ``pos`` (..., 2)."""
    p = np.asarray(pos, dtype=float)
    flat = p.reshape(1, -1, 2)
    st = np.zeros((1, flat.shape[1], 6))
    st[..., 1:3] = flat
    out = np.empty((1, flat.shape[1], 2))
    flow_into(f, st, np.zeros((flat.shape[1], 2)), out)
    return out.reshape(p.shape)
