"""The kinematic model: the learner's light, batched approximation of the physics world.

Plain, it turns and changes speed instantly to the command. Each extension of the catalogue
(:mod:`world.effects`) adds one effect, with parameters a fit can set.
"""

from __future__ import annotations

import math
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

    actuators = None  # commands are met by kinematics, not by thrust and rudder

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
        # a full-rate sub-step's rotation, worked out once, with the C library's cos and sin as in the kernel
        self._turn_cos = np.array([math.cos(x) if math.isfinite(x) else 1.0 for x in self._max_turn])
        self._turn_sin = np.array([math.sin(x) if math.isfinite(x) else 0.0 for x in self._max_turn])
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

    def occluded(self) -> None:
        """The model has no obstacles: nothing ever blocks the line of sight."""
        return None

    def kernel_args(self) -> tuple[bool, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float, float, float]:
        """The parameters :func:`move_one` takes after the state and the command, in its order."""
        cx, cy = self._current
        return (self._plain, self._k, self._lag_keep, self._max_turn, self._turn_cos, self._turn_sin, self._drag, self._slip,
                float(cx), float(cy))  # fmt: skip

    def agent_args(self, a: int) -> tuple[bool, int, float, float, float, float, float, float, float, float]:
        """:meth:`kernel_args` for agent ``a`` alone: :func:`move_one`'s own parameters, as scalars."""
        plain, k, lag, turn, c, s, drag, slip, cx, cy = self.kernel_args()
        return plain, k, float(lag[a]), float(turn[a]), float(c[a]), float(s[a]), drag, slip, cx, cy

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        _move(self.pos, self.heading, self.turn_rate, self.speed, self._vrel, cmd_heading, cmd_speed, *self.kernel_args())


@T.jit
def _move(pos, heading, turn_rate, speed, vrel, cmd_h, cmd_s, plain, k, lag_keep, max_turn, turn_c, turn_s, drag, slip,
          cx, cy):  # fmt: skip
    """``k`` sub-steps of every agent of every episode, in place (see :func:`move_one`)."""
    for a in range(2):
        for i in range(pos.shape[1]):
            pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1], speed[a, i] = move_one(
                pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1], cmd_h[a, i],
                cmd_s[a, i], plain, k, lag_keep[a], max_turn[a], turn_c[a], turn_s[a], drag, slip, cx, cy,
            )  # fmt: skip


@T.jit
def move_one(px: float, py: float, hd: float, turn_rate: float, vx: float, vy: float, cmd_h: float, cmd_s: float,
             plain: bool, k: int, lag_keep: float, max_turn: float, turn_c: float, turn_s: float, drag: float, slip: float,
             cx: float, cy: float) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """One agent's ``k`` sub-steps, each in the physics engine's order: move with the velocity and
    turn rate the sub-step starts with (plus the current); then set the turn rate toward the
    commanded heading (rate-limited), and the forward speed (lagged toward the command, less drag)
    and sideways velocity (slipping) in the frame half-way through the coming turn, both less drag.
    So a command acts one sub-step late, as in Chipmunk, and fitted lags and limits are the physical
    ones. Plain (no lag, turn limit, drag or slip): the command is met at once.

    ``turn_c`` and ``turn_s`` are cos and sin of ``max_turn`` (the same values ``np.cos`` and
    ``np.sin`` would give). Returns the new (x, y, heading, turn rate, vx, vy, speed); scalars in
    and out, so the batched loop and the learner's compiled playout share this one copy."""
    h = 1.0 / k
    if plain:
        vx, vy = cmd_s * np.cos(cmd_h), cmd_s * np.sin(cmd_h)
        return px + (vx + cx), py + (vy + cy), cmd_h, 0.0, vx, vy, abs(cmd_s)
    lost = 1.0 - drag  # the share of velocity drag takes in one sub-step
    gain = 1.0 - lag_keep
    u = turn_rate * h  # the turn of one sub-step
    goal = cmd_s
    err = T.wrap(cmd_h - hd)  # what is left of the commanded turn; only ever shrinks toward 0
    c, s = 0.0, 0.0
    mid, step_c, step_s, step = np.nan, 1.0, 0.0, 0.0
    for j in range(k):
        if abs(u) <= 1e-12 and abs(err) <= 1e-12:
            # the heading holds for the rest of the step: speed and sideways velocity decay
            # geometrically, so the remaining sub-steps have a closed form
            px, py, vx, vy = _straight(px, py, vx, vy, hd, goal, gain, lost, slip, k - j, h, cx, cy)
            u = 0.0
            break
        px += (vx + cx) * h
        py += (vy + cy) * h
        hd += u
        err -= u
        u_new = min(max(err, -max_turn), max_turn)
        if np.isnan(mid):
            mid = hd + 0.5 * u_new
            c, s = np.cos(mid), np.sin(mid)
        else:  # the frame turns by the mean of two sub-steps' turns: rotate, no new trigonometry
            d = 0.5 * (u + u_new)
            if d != 0.0:
                if d != step:
                    if d == max_turn:  # turning at the full rate
                        step, step_c, step_s = d, turn_c, turn_s
                    elif d == -max_turn:  # sine is odd and cosine even, to the bit
                        step, step_c, step_s = d, turn_c, -turn_s
                    else:
                        step, step_c, step_s = d, np.cos(d), np.sin(d)
                c, s = c * step_c - s * step_s, s * step_c + c * step_s
        u = u_new
        fwd = vx * c + vy * s
        lat = -vx * s + vy * c
        fwd += gain * (goal - fwd) - lost * fwd
        lat = lat * slip - lost * lat
        vx, vy = fwd * c - lat * s, fwd * s + lat * c
    return px, py, T.wrap(hd), u / h, vx, vy, np.sqrt(vx * vx + vy * vy)


@T.jit
def _straight(px, py, vx, vy, hd, goal, gain, lost, slip, m, h, cx, cy):
    """``m`` sub-steps at a fixed heading, summed in closed form: forward speed follows
    f' = r f + gain goal with r = 1 - gain - lost, sideways velocity l' = q l with q = slip - lost,
    and positions move with each sub-step's starting velocity."""
    c, s = np.cos(hd), np.sin(hd)
    f0 = vx * c + vy * s
    l0 = -vx * s + vy * c
    r = 1.0 - gain - lost
    q = slip - lost
    if abs(1.0 - r) > 1e-12:
        f_inf = gain * goal / (1.0 - r)
        rm = r**m
        f_sum = m * f_inf + (f0 - f_inf) * (1.0 - rm) / (1.0 - r)
        f_m = f_inf + (f0 - f_inf) * rm
    else:
        f_sum, f_m = m * f0, f0
    qm = q**m
    l_sum = l0 * (1.0 - qm) / (1.0 - q) if abs(1.0 - q) > 1e-12 else m * l0
    l_m = l0 * qm
    px += h * (f_sum * c - l_sum * s + m * cx)
    py += h * (f_sum * s + l_sum * c + m * cy)
    return px, py, f_m * c - l_m * s, f_m * s + l_m * c
