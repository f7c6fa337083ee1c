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
    substeps: int = field(default=8, metadata={"min": 1, "max": 50, "doc": "used only with extensions"})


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
        self._plain = not continuous

    def reset(self, placement: T.Placement) -> None:
        self.pos = placement.pos.copy()
        self.heading = placement.heading.copy()
        self.speed = placement.speed.copy()
        self.turn_rate = np.zeros_like(self.heading)
        d = np.stack([np.cos(self.heading), np.sin(self.heading)], axis=-1)
        self._vrel = d * self.speed[..., None]

    @property
    def vel(self) -> np.ndarray:
        """Ground velocity (water-relative velocity plus the current)."""
        return self._vrel + self._current

    def set_state(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, turn_rate: np.ndarray | None = None) -> None:
        """Put the model in a given (e.g. observed) state: for replaying logged transitions."""
        self.pos = np.array(pos, dtype=float)
        self.heading = np.array(heading, dtype=float)
        self.turn_rate = np.zeros_like(self.heading) if turn_rate is None else np.array(turn_rate, dtype=float)
        self._vrel = np.array(vel, dtype=float) - self._current
        self.speed = np.hypot(self._vrel[..., 0], self._vrel[..., 1])

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        cx, cy = self._current
        _move(
            self.pos, self.heading, self.turn_rate, self.speed, self._vrel, cmd_heading, cmd_speed, self._plain,
            self._k, self._lag_keep, self._max_turn, self._drag, self._slip, cx, cy,
        )  # fmt: skip


@T.jit
def _move(pos, heading, turn_rate, speed, vrel, cmd_h, cmd_s, plain, k, lag_keep, max_turn, drag, slip, cx, cy):
    """``k`` sub-steps, each in the physics engine's order: move with the velocity and turn rate the
    sub-step starts with (plus the current); then set the turn rate toward the commanded heading
    (rate-limited), and the forward speed (lagged toward the command, less drag) and sideways
    velocity (slipping) in the frame half-way through the coming turn, both less drag. So a command
    acts one sub-step late, as in Chipmunk, and fitted lags and limits are the physical ones.
    Plain (no lag, turn limit, drag or slip): the command is met at once."""
    h = 1.0 / k
    if plain:
        for a in range(2):
            for i in range(pos.shape[1]):
                hd, v = cmd_h[a, i], cmd_s[a, i]
                vx, vy = v * np.cos(hd), v * np.sin(hd)
                heading[a, i], vrel[a, i, 0], vrel[a, i, 1], speed[a, i] = hd, vx, vy, abs(v)
                turn_rate[a, i] = 0.0
                pos[a, i, 0] += vx + cx
                pos[a, i, 1] += vy + cy
        return
    lost = 1.0 - drag  # the share of velocity drag takes in one sub-step
    for a in range(2):
        gain = 1.0 - lag_keep[a]
        for i in range(pos.shape[1]):
            hd, vx, vy = heading[a, i], vrel[a, i, 0], vrel[a, i, 1]
            px, py = pos[a, i, 0], pos[a, i, 1]
            u = turn_rate[a, i] * h  # the turn of one sub-step
            goal = cmd_s[a, i]
            last = np.nan
            c, s = 0.0, 0.0
            for _ in range(k):
                px += (vx + cx) * h
                py += (vy + cy) * h
                hd = T.wrap(hd + u)
                u = min(max(T.wrap(cmd_h[a, i] - hd), -max_turn[a]), max_turn[a])
                mid = hd + 0.5 * u
                if mid != last:  # no new trigonometry while the heading holds
                    c, s, last = np.cos(mid), np.sin(mid), mid
                fwd = vx * c + vy * s
                lat = -vx * s + vy * c
                fwd += gain * (goal - fwd) - lost * fwd
                lat = lat * slip - lost * lat
                vx, vy = fwd * c - lat * s, fwd * s + lat * c
            heading[a, i], vrel[a, i, 0], vrel[a, i, 1] = hd, vx, vy
            turn_rate[a, i] = u / h
            pos[a, i, 0], pos[a, i, 1] = px, py
            speed[a, i] = np.sqrt(vx * vx + vy * vy)
