"""Obstacles of the physics world: static Pymunk shapes (rocks, a shore) that the bodies collide with and
that block the tracker's sensors along the line of sight (Pymunk's segment queries).

Each episode of a batch has its own copy of the field of obstacles, far from every other episode's in the one
space, so Chipmunk's broad phase never pairs bodies of different episodes. An episode whose
placement would start an agent inside an obstacle, or with the line of sight blocked, is moved as a whole
(both agents by one offset, so what the task and the model see, which is relative, is unchanged) to the
first clear spot on a spiral around the origin; where none is clear the world says so.
"""

from __future__ import annotations

import numpy as np
import pymunk

from .errors import InputError
from .params import Obstacles

ROCK, AGENT = 0b01, 0b10
_SEES_ROCKS = pymunk.ShapeFilter(mask=ROCK)
_TRIES = 400  # spiral points tried per episode
_SPACING = 150.0  # distance units between spiral points


MAX_TRAVEL = 200 * 2000.0  # farther than an agent gets in an episode: the longest one (200 steps) at 2000 per step


def spacing(obstacles: Obstacles) -> float:
    """How far apart episodes sit in the shared space, so that no agent ever meets another episode's obstacles."""
    box = _bounds(obstacles)
    extent = float(np.abs(box).max()) if len(box) else 0.0
    return 2.0 * (extent + MAX_TRAVEL)


def add_to(space: pymunk.Space, obstacles: Obstacles, at: tuple[float, float] = (0.0, 0.0)) -> None:
    """The obstacles as static shapes of ``space``, shifted by ``at``: rigid, without bounce."""
    ox, oy = at
    shapes: list[pymunk.Shape] = [pymunk.Circle(space.static_body, r.radius, (r.x + ox, r.y + oy)) for r in obstacles.rocks]
    shapes += [pymunk.Segment(space.static_body, (s.start[0] + ox, s.start[1] + oy), (s.end[0] + ox, s.end[1] + oy), s.radius)
               for s in obstacles.shores]  # fmt: skip
    for sh in shapes:
        sh.elasticity = 0.0
        sh.friction = obstacles.friction
        sh.filter = pymunk.ShapeFilter(categories=ROCK, mask=AGENT)
    space.add(*shapes)


def agent_shape(body: pymunk.Body, obstacles: Obstacles) -> pymunk.Circle:
    """An agent's collision circle: it meets obstacles only, never another agent (of any episode)."""
    sh = pymunk.Circle(body, obstacles.agent_radius)
    sh.elasticity = 0.0
    sh.friction = obstacles.friction
    sh.filter = pymunk.ShapeFilter(categories=AGENT, mask=ROCK)
    return sh


def _bounds(obstacles: Obstacles) -> np.ndarray:
    """(k, 4) bounding boxes (x0, y0, x1, y1) of the obstacles."""
    boxes = [(r.x - r.radius, r.y - r.radius, r.x + r.radius, r.y + r.radius) for r in obstacles.rocks]
    for s in obstacles.shores:
        (ax, ay), (bx, by) = s.start, s.end
        boxes.append((min(ax, bx) - s.radius, min(ay, by) - s.radius, max(ax, bx) + s.radius, max(ay, by) + s.radius))
    return np.array(boxes, dtype=float).reshape(-1, 4)


def occluded(space: pymunk.Space, obstacles: Obstacles, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether an obstacle cuts the segment from ``a`` to ``b`` (each (N, 2)), by Pymunk's segment query.

    Only segments whose bounding box meets an obstacle's are asked."""
    n = a.shape[0]
    out = np.zeros(n, dtype=bool)
    if not obstacles.any or n == 0:
        return out
    box = _bounds(obstacles)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    near = ((lo[:, None, 0] <= box[None, :, 2]) & (hi[:, None, 0] >= box[None, :, 0]) & (lo[:, None, 1] <= box[None, :, 3])
            & (hi[:, None, 1] >= box[None, :, 1])).any(axis=1)  # fmt: skip
    for i in np.flatnonzero(near):
        out[i] = _blocked(space, a[i], b[i])
    return out


def _blocked(space: pymunk.Space, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether an obstacle of ``space`` cuts the segment from ``a`` to ``b``."""
    return space.segment_query_first(tuple(a), tuple(b), 0.0, _SEES_ROCKS) is not None


def _inside(space: pymunk.Space, p: np.ndarray, clearance: float) -> bool:
    """Whether ``p`` lies within ``clearance`` of an obstacle of ``space``."""
    return space.point_query_nearest(tuple(p), clearance, _SEES_ROCKS) is not None


def clear_offsets(space: pymunk.Space, obstacles: Obstacles, pos: np.ndarray) -> np.ndarray:
    """(N, 2) offsets that move each episode's agents (pos (2, N, 2)) clear of every obstacle, with a line of
    sight: the first clear point of a spiral around the origin (0 when the placement is clear already)."""
    n = pos.shape[1]
    off = np.zeros((n, 2))
    if not obstacles.any:
        return off
    k = np.arange(_TRIES)
    ang = k * np.pi * (3.0 - np.sqrt(5.0))  # golden-angle spiral: evenly spread, the first point is the origin
    spiral = np.stack([np.cos(ang), np.sin(ang)], axis=1) * (_SPACING * np.sqrt(k))[:, None]
    clearance = obstacles.agent_radius * 1.5
    for i in range(n):
        for d in spiral:
            a, b = pos[0, i] + d, pos[1, i] + d
            if not (_inside(space, a, clearance) or _inside(space, b, clearance) or _blocked(space, a, b)):
                off[i] = d
                break
        else:
            raise InputError(f"world.physics.obstacles: no clear start for an episode within {_SPACING * np.sqrt(_TRIES):g} "
                             "of the origin (both agents outside every obstacle, with a line of sight); the obstacles "
                             "cover the arena: leave room")  # fmt: skip
    return off


def room(obstacles: Obstacles, near: float, far: float) -> str | None:
    """Why some start (the tracker at the origin, the target ``near`` to ``far`` away on any bearing) would find no
    clear spot, or ``None``: the load-time check of what :func:`clear_offsets` does per episode."""
    if not obstacles.any:
        return None
    probe = pymunk.Space()
    add_to(probe, obstacles)
    r, b = np.meshgrid(np.linspace(near, far, 3), np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False))
    pos = np.zeros((2, r.size, 2))
    pos[1] = np.stack([(r * np.cos(b)).ravel(), (r * np.sin(b)).ravel()], axis=1)
    try:
        clear_offsets(probe, obstacles, pos)
    except InputError as e:
        return str(e).removeprefix("world.physics.obstacles: ")
    return None
