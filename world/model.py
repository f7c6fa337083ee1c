"""The kinematic model: the learner's light, batched approximation of the physics world.

Plain, it turns and changes speed instantly to the command. Each extension of the catalogue
(:mod:`world.effects`) adds one effect, with parameters a fit can set.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import task as T
from .effects import Extensions, current_velocity, drag_keep, slip_keep


@dataclass(frozen=True)
class ModelParams:
    extensions: Extensions = Extensions()
    substeps: int = field(default=4, metadata={"min": 1, "max": 50, "doc": "used only with extensions"})


class KinematicModel:
    """Moves a batch of episodes; state arrays are (agent, episode, ...)."""

    def __init__(self, params: ModelParams = ModelParams()) -> None:
        self.params = params
        ext = params.extensions
        self.effects = ext
        self._current = current_velocity(ext)
        continuous = any(getattr(ext, k) is not None for k in ("speed_lag", "turn_rate_limit", "drag", "lateral_slip"))
        self._k = params.substeps if continuous else 1
        h = 1.0 / self._k
        lag = ext.speed_lag
        taus = np.array([lag.tracker, lag.target]) if lag else np.zeros(2)
        self._lag_keep = np.exp(-h / np.maximum(taus, 1e-300))
        lim = ext.turn_rate_limit
        rates = np.deg2rad([lim.tracker_deg, lim.target_deg]) if lim else np.full(2, np.inf)
        self._max_turn = rates * h
        self._drag = drag_keep(ext, h)
        self._slip = slip_keep(ext, h)
        # Lag with drag: dv/dt = (cmd - v) / tau - lam v, so v -> cmd / (1 + lam tau). Without a lag
        # the command is met instantly and drag has nothing to act against.
        lam = -np.log(drag_keep(ext, 1.0))
        self._top = 1.0 / (1.0 + lam * taus)

    def reset(self, placement: T.Placement) -> None:
        self.pos = placement.pos.copy()
        self.heading = placement.heading.copy()
        self.speed = placement.speed.copy()
        d = np.stack([np.cos(self.heading), np.sin(self.heading)], axis=-1)
        self._vrel = d * self.speed[..., None]

    @property
    def vel(self) -> np.ndarray:
        """Ground velocity (water-relative velocity plus the current)."""
        return self._vrel + self._current

    def set_state(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray) -> None:
        """Put the model in a given (e.g. observed) state: for replaying logged transitions."""
        self.pos = np.array(pos, dtype=float)
        self.heading = np.array(heading, dtype=float)
        self._vrel = np.array(vel, dtype=float) - self._current
        self.speed = np.hypot(self._vrel[..., 0], self._vrel[..., 1])

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        cx, cy = self._current
        _move(
            self.pos, self.heading, self.speed, self._vrel, cmd_heading, cmd_speed, self._k,
            self._lag_keep, self._top, self._max_turn, self._drag, self._slip, cx, cy,
        )  # fmt: skip


@T.jit
def _move(pos, heading, speed, vrel, cmd_h, cmd_s, k, lag_keep, top, max_turn, drag, slip, cx, cy):
    """``k`` sub-steps of: turn (rate-limited), forward speed (lagged toward the command, less
    drag), sideways velocity (slipping), then drift with the current. Plain (k = 1): instant."""
    h = 1.0 / k
    if k == 1 and np.isinf(max_turn[0]) and np.isinf(max_turn[1]) and slip == 0.0:
        for a in range(2):  # the plain model: the command is met at once
            for i in range(pos.shape[1]):
                hd, v = cmd_h[a, i], cmd_s[a, i] * top[a]
                vx, vy = v * np.cos(hd), v * np.sin(hd)
                heading[a, i], vrel[a, i, 0], vrel[a, i, 1], speed[a, i] = hd, vx, vy, abs(v)
                pos[a, i, 0] += vx + cx
                pos[a, i, 1] += vy + cy
        return
    for a in range(2):
        for i in range(pos.shape[1]):
            hd, vx, vy = heading[a, i], vrel[a, i, 0], vrel[a, i, 1]
            px, py = pos[a, i, 0], pos[a, i, 1]
            for _ in range(k):
                err = T.wrap(cmd_h[a, i] - hd)
                hd = T.wrap(hd + min(max(err, -max_turn[a]), max_turn[a]))
                c, s = np.cos(hd), np.sin(hd)
                fwd = vx * c + vy * s
                lat = -vx * s + vy * c
                goal = cmd_s[a, i] * top[a]
                fwd = goal + (fwd - goal) * lag_keep[a] * drag
                lat = lat * slip * drag
                vx, vy = fwd * c - lat * s, fwd * s + lat * c
                px += (vx + cx) * h
                py += (vy + cy) * h
            heading[a, i], vrel[a, i, 0], vrel[a, i, 1] = hd, vx, vy
            pos[a, i, 0], pos[a, i, 1] = px, py
            speed[a, i] = np.sqrt(vx * vx + vy * vy)
