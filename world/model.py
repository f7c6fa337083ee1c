"""The kinematic model: the learner's light, batched approximation of the physics world.

Plain, it turns and changes speed instantly to the command. Each extension of the catalogue
(:mod:`world.effects`) adds one effect, with parameters a fit can set.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from . import task as T
from .borrowed import borrowed
from .effects import ACTUATOR, SensorBias, bound, current_velocity, delay_steps, drag_keep, range_bias, slip_keep
from .params import ModelParams
from .residual import correct_one, features_one, swing_one
from .residual_terms import WIDTH

# Columns of the per-agent parameter row that :func:`move_one` reads (one row per agent, :meth:`KinematicModel.table`).
(M_PLAIN, M_K, M_LAG_KEEP, M_MAX_TURN, M_TURN_C, M_TURN_S, M_DRAG, M_SLIP, M_CX, M_CY, M_ACTUATED, M_TAU, M_TAU_SLOPE,
 M_ACCEL, M_POWER, M_BRAKE, M_TURN_ACC, M_TURN_PER_SPEED, M_RESIDUAL, M_LAG) = range(20)  # fmt: skip
M_WEIGHTS = 20  # then the residual's 4 x WIDTH weights (world.residual)
COLUMNS = M_WEIGHTS + 4 * WIDTH
CONTINUOUS = ("speed_lag", "turn_rate_limit", "drag", "lateral_slip", *ACTUATOR)


class KinematicModel:
    """Moves a batch of episodes; state arrays are (agent, episode, ...)."""

    actuators = None  # commands are met by kinematics, not by thrust and rudder

    def __init__(self, params: ModelParams = ModelParams()) -> None:  # noqa: B008 (frozen, from world.params)
        self.params = params
        ext = params.extensions
        # the residual's constant on the range reading reads as a sensor bias (the sensing is the task's)
        r = params.residual.range_reading
        self.effects = ext if r == 0.0 else dataclasses.replace(ext, sensor_bias=SensorBias(range_bias(ext) + r))
        # the water's velocity, plus each agent's constant world-frame residual (a drift of its own: a current the
        # catalogue did not name moves the body, not its velocity through the water)
        self._current = current_velocity(ext)
        if params.residual.any:
            self._current = self._current + params.residual.drift()[:, None, :]
        self._tables = table(params)[None]
        self.depth = max(params.residual.lags())  # commands the state keeps: as far back as the residual reads
        self.member = np.zeros(0, np.int64)

    @classmethod
    def over(cls, members: Sequence[ModelParams]) -> KinematicModel:
        """One model whose episodes differ in their dynamics: the episode of draws ``r`` moves as ``members[r %
        len(members)]``, so every strategy that plays an episode meets the same member in it. The members may
        differ in everything the model's table holds, not in what the episode loop or the sensors read (a delay,
        a sensor's bias) or in their current and drift."""
        model, *rest = (cls(m) for m in members)
        for other in rest:
            same = (delay_steps(other.effects) == delay_steps(model.effects)
                    and range_bias(other.effects) == range_bias(model.effects)
                    and np.array_equal(other._current, model._current))  # fmt: skip
            if not same:
                raise ValueError("an ensemble's members share their delay, sensor bias, current and drift")
        model._tables = np.concatenate([model._tables, *(other._tables for other in rest)])
        model.depth = max(m.depth for m in (model, *rest))
        return model

    def _assign(self, n: int, rows: np.ndarray | None) -> None:
        """Each episode's member: that of its row of draws (of its place in the batch without rows)."""
        rows = np.arange(n) if rows is None else np.asarray(rows, np.int64)
        self.member = rows % self._tables.shape[0]

    def reset(self, placement: T.Placement) -> None:
        self._assign(placement.pos.shape[1], placement.rows)
        self.pos = placement.pos.copy()
        self.heading = placement.heading.copy()
        self.speed = placement.speed.copy()
        self.turn_rate = np.zeros_like(self.heading)
        d = np.stack([np.cos(self.heading), np.sin(self.heading)], axis=-1)
        self.vrel = d * self.speed[..., None]
        ground = np.hypot(self.vel[..., 0], self.vel[..., 1])
        self.prev = self._history(ground)  # the (turn, speed) commanded before: none yet

    @property
    def water(self) -> np.ndarray:
        """(2, 2) each agent's velocity of the water under it, as the model moves it: the current plus the residual's
        drift (ground velocity less this is the velocity through the water)."""
        return np.broadcast_to(self._current, (2, 1, 2)).reshape(2, 2)

    @property
    def vel(self) -> np.ndarray:
        """Ground velocity (water-relative velocity plus the current)."""
        return self.vrel + self._current

    def set_state(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, turn_rate: np.ndarray | None = None,
                  prev: np.ndarray | None = None) -> None:  # fmt: skip
        """Put the model in a given (e.g. observed) state: for replaying logged transitions. ``prev`` (..., depth, 2)
        is the (turn, speed) commanded ``depth`` steps before to the step before, oldest first (the residual's
        ``*_prev`` terms read it; default: as before an episode's first command)."""
        self.pos = np.array(pos, dtype=float)
        self.heading = np.array(heading, dtype=float)
        self._assign(self.heading.shape[-1], None)
        self.turn_rate = np.zeros_like(self.heading) if turn_rate is None else np.array(turn_rate, dtype=float)
        self.vrel = np.array(vel, dtype=float) - self._current
        self.speed = np.hypot(self.vrel[..., 0], self.vrel[..., 1])
        ground = np.hypot(np.asarray(vel)[..., 0], np.asarray(vel)[..., 1])
        self.prev = self._history(ground) if prev is None else np.array(prev, dtype=float)
        if self.prev.shape != (*self.heading.shape, self.depth, 2):
            raise ValueError(f"prev: shape {self.prev.shape}; the model keeps {(*self.heading.shape, self.depth, 2)}")

    def _history(self, ground: np.ndarray) -> np.ndarray:
        """(..., depth, 2): the commands kept before an episode's first, each no turn at the body's ``ground`` speed."""
        now = np.stack([np.zeros_like(ground), ground], axis=-1)
        return np.ascontiguousarray(np.repeat(now[..., None, :], self.depth, axis=-2))

    def occluded(self) -> None:
        """The model has no obstacles: nothing ever blocks the line of sight."""
        return None

    @property
    def tables(self) -> np.ndarray:
        """(members, 2, COLUMNS) per-agent parameters in the ``M_*`` columns: what :func:`move_one` takes after the
        command; episode ``i`` moves with member ``self.member[i]`` (one member unless made by :meth:`over`)."""
        return self._tables

    def move(self, cmd_heading: np.ndarray, cmd_speed: np.ndarray) -> None:
        if len(self.member) != self.pos.shape[1]:  # the kernel does not check its indices
            raise RuntimeError("the model moves episodes it was not reset or set for")
        _move(self.pos, self.heading, self.turn_rate, self.speed, self.vrel, self.prev, cmd_heading, cmd_speed,
              self._tables, self.member)  # fmt: skip


def table(params: ModelParams) -> np.ndarray:
    """The model's parameters per agent (rows tracker, target), worked out once: sub-step keeps, the full-rate
    rotation's cos and sin (with the C library's, as the kernel would), the actuator bounds."""
    ext = params.extensions
    continuous = any(getattr(ext, k) is not None for k in CONTINUOUS)
    k = params.substeps if continuous else 1
    h = 1.0 / k
    lag = ext.speed_lag
    taus = np.array([lag.tracker, lag.target]) if lag else np.zeros(2)
    lim = ext.turn_rate_limit
    rates = np.deg2rad([lim.tracker_deg, lim.target_deg]) if lim else np.full(2, np.inf)
    max_turn = rates * h
    cx, cy = current_velocity(ext)
    acc, ta, st, lb = ext.acceleration_limit, ext.turn_acceleration, ext.speed_turn_limit, ext.lag_by_speed
    out = np.empty((2, COLUMNS))
    weights = params.residual.weights()
    for a in range(2):
        r = out[a]
        r[M_PLAIN], r[M_K] = float(not continuous), float(k)
        r[M_LAG_KEEP] = np.exp(-h / np.maximum(taus[a], 1e-300))
        r[M_MAX_TURN] = max_turn[a]
        r[M_TURN_C] = math.cos(max_turn[a]) if math.isfinite(max_turn[a]) else 1.0
        r[M_TURN_S] = math.sin(max_turn[a]) if math.isfinite(max_turn[a]) else 0.0
        r[M_DRAG], r[M_SLIP], r[M_CX], r[M_CY] = drag_keep(ext, h), slip_keep(ext, h), cx, cy
        r[M_ACTUATED] = float(any(e is not None for e in (acc, ta, st, lb)))
        r[M_TAU] = taus[a]
        r[M_TAU_SLOPE] = 0.0 if lb is None else (lb.tracker, lb.target)[a] / 1000.0
        who = ("tracker", "target")[a]
        for col, e, name, scale in ((M_ACCEL, acc, "", 1.0), (M_POWER, acc, "_power", 1.0), (M_BRAKE, acc, "_brake", 1.0),
                                    (M_TURN_ACC, ta, "_deg", np.pi / 180.0),
                                    (M_TURN_PER_SPEED, st, "_deg", np.pi / 180.0 / 100.0)):  # fmt: skip
            r[col] = np.inf if e is None else bound(getattr(e, who + name), type(e), who + name) * scale
        r[M_RESIDUAL] = float(weights[a].any())
        r[M_LAG] = params.residual.lags()[a]
        r[M_WEIGHTS:] = weights[a]
    return out


@T.jit
def _move(pos, heading, turn_rate, speed, vrel, prev, cmd_h, cmd_s, tables, member):
    """One decision step of every agent of every episode, in place (see :func:`step_kept`); episode ``i`` with
    the rows ``tables[member[i]]``."""
    f = np.empty(4 * WIDTH)
    for a in range(2):
        j, m = -1, borrowed(tables[0, a])
        for i in range(pos.shape[1]):
            if member[i] != j:  # a member's row borrowed once, not viewed per episode (``world.borrowed``)
                j, m = member[i], borrowed(tables[member[i], a])
            if m[M_RESIDUAL] == 0.0:  # nothing reads the kept commands: no view of them (step_kept's own first test)
                out = move_one(pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1],
                               cmd_h[a, i], cmd_s[a, i], m)  # fmt: skip
            else:
                out = step_kept(pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1],
                                prev[a, i], cmd_h[a, i], cmd_s[a, i], m, f)  # fmt: skip
            pos[a, i, 0], pos[a, i, 1], heading[a, i], turn_rate[a, i], vrel[a, i, 0], vrel[a, i, 1], speed[a, i] = out


@T.jit
def step_kept(px: float, py: float, hd: float, turn_rate: float, vx: float, vy: float, kept: np.ndarray, cmd_h: float,
              cmd_s: float, m: np.ndarray, f: np.ndarray) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """:func:`step_one` with the commands the agent was given before, ``kept`` (depth, 2: the turn asked from the
    heading of the time, and the speed; oldest first; in place): its ``*_prev`` terms read the one ``m[M_LAG]``
    steps back, and the command just given joins the end. Without a residual nothing reads them, and they stay.
    Returns the new (x, y, heading, turn rate, vx, vy, speed)."""
    if m[M_RESIDUAL] == 0.0:
        return move_one(px, py, hd, turn_rate, vx, vy, cmd_h, cmd_s, m)
    d = kept.shape[0]
    j = d - int(m[M_LAG])
    turn = T.wrap(cmd_h - hd)
    out = step_one(px, py, hd, turn_rate, vx, vy, kept[j, 0], kept[j, 1], cmd_h, cmd_s, m, f)
    for q in range(d - 1):
        kept[q, 0], kept[q, 1] = kept[q + 1, 0], kept[q + 1, 1]
    kept[d - 1, 0], kept[d - 1, 1] = turn, cmd_s
    return out


@T.jit
def step_one(px: float, py: float, hd: float, turn_rate: float, vx: float, vy: float, turn_prev: float,
             v_cmd_prev: float, cmd_h: float, cmd_s: float, m: np.ndarray,
             f: np.ndarray) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """:func:`move_one`, then the residual's corrections (``world.residual``) from the terms at the step's start
    (``f`` is scratch space for them); (``turn_prev``, ``v_cmd_prev``) is the earlier command its ``*_prev``
    terms read. Returns :func:`move_one`'s state."""
    if m[M_RESIDUAL] == 0.0:
        return move_one(px, py, hd, turn_rate, vx, vy, cmd_h, cmd_s, m)
    w = m[M_WEIGHTS:]
    gx, gy, h0 = vx + m[M_CX] + w[0], vy + m[M_CY] + w[WIDTH], hd  # the ground velocity and heading it starts with
    features_one(gx, gy, h0, cmd_h, cmd_s, turn_prev, v_cmd_prev, f)
    px, py, hd, tr, vx, vy, v = move_one(px, py, hd, turn_rate, vx, vy, cmd_h, cmd_s, m)
    swing_one(gx, gy, h0, T.wrap(hd - h0), f)
    px, py, hd, vx, vy = correct_one(w, f, px, py, hd, vx, vy)
    return px, py, hd, tr, vx, vy, np.sqrt(vx * vx + vy * vy)


@T.jit
def move_one(px: float, py: float, hd: float, turn_rate: float, vx: float, vy: float, cmd_h: float, cmd_s: float,
             m: np.ndarray) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """One agent's decision step of ``k`` sub-steps, each in the physics engine's order: move with the
    velocity and turn rate the sub-step starts with (plus the current); then set the turn rate toward the
    commanded heading (rate-limited), and the forward speed (lagged toward the command, less drag)
    and sideways velocity (slipping) in the frame half-way through the coming turn, both less drag.
    So a command acts one sub-step late, as in Chipmunk, and fitted lags and limits are the physical
    ones. Plain (no lag, turn limit, drag or slip): the command is met at once. With an actuator effect,
    :func:`_actuated` takes the step.

    ``m`` is the agent's row of :attr:`KinematicModel.tables`. Returns the new (x, y, heading, turn rate,
    vx, vy, speed); scalars in and out, so the batched loop and the learner's compiled playout share this
    one copy."""
    cx, cy = m[M_CX], m[M_CY]
    if m[M_PLAIN] != 0.0:
        vx, vy = cmd_s * np.cos(cmd_h), cmd_s * np.sin(cmd_h)
        return px + (vx + cx), py + (vy + cy), cmd_h, 0.0, vx, vy, abs(cmd_s)
    if m[M_ACTUATED] != 0.0:
        return _actuated(px, py, hd, turn_rate, vx, vy, cmd_h, cmd_s, m)
    k = int(m[M_K])
    lag_keep, max_turn, turn_c, turn_s, drag, slip = m[M_LAG_KEEP], m[M_MAX_TURN], m[M_TURN_C], m[M_TURN_S], m[M_DRAG], m[M_SLIP]
    h = 1.0 / k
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
def _actuated(px, py, hd, turn_rate, vx, vy, cmd_h, cmd_s, m):
    """:func:`move_one`'s sub-steps with the actuator effects. The turn per sub-step heads for what is left
    of the commanded turn, no faster than the heading can still stop in (the turn acceleration's braking
    curve), within the turn-rate limit and the speed's share of it, and changes by at most the turn
    acceleration. The forward speed's lagged step (its time constant growing with speed) is bounded by
    min(accel, power / speed) when it speeds the body up, by the brake when it slows it down."""
    k = int(m[M_K])
    h = 1.0 / k
    cx, cy, drag, slip = m[M_CX], m[M_CY], m[M_DRAG], m[M_SLIP]
    lost = 1.0 - drag
    max_turn = m[M_MAX_TURN]
    alpha = m[M_TURN_ACC] * h * h  # the largest change of a sub-step's turn from one sub-step to the next
    per_speed = m[M_TURN_PER_SPEED] * h
    tau, slope = m[M_TAU], m[M_TAU_SLOPE]
    accel, power, brake = m[M_ACCEL] * h, m[M_POWER] * h, m[M_BRAKE] * h
    fixed_gain = 1.0 - m[M_LAG_KEEP]
    u = turn_rate * h
    goal = cmd_s
    err = T.wrap(cmd_h - hd)
    for _ in range(k):
        px += (vx + cx) * h
        py += (vy + cy) * h
        hd += u
        err -= u
        c0, s0 = np.cos(hd), np.sin(hd)
        fwd0 = vx * c0 + vy * s0
        cap = min(max_turn, per_speed * abs(fwd0))
        want = err
        if np.isfinite(alpha):  # no faster than what can stop within the turn that is left
            room = np.sqrt(2.0 * alpha * abs(err))
            want = min(max(want, -room), room)
            want = min(max(want, u - alpha), u + alpha)
        u_new = min(max(want, -cap), cap)
        mid = hd + 0.5 * u_new
        c, s = np.cos(mid), np.sin(mid)
        u = u_new
        fwd = vx * c + vy * s
        lat = -vx * s + vy * c
        gain = fixed_gain
        if slope != 0.0:
            t = max(tau + slope * abs(fwd), 0.0)
            gain = 1.0 - np.exp(-h / t) if t > 0.0 else 1.0
        dv = gain * (goal - fwd)
        if dv * fwd > 0.0 or (fwd == 0.0 and dv != 0.0):  # speeding up: thrust and power bound it
            bound = min(accel, power / max(abs(fwd), 1e-9))
            dv = min(max(dv, -bound), bound)
        else:
            dv = min(max(dv, -brake), brake)
        fwd += dv - lost * fwd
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
