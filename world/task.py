"""The task, defined once: placement, target behaviour, detection, flee, tracking, payoff, readings.

Both simulators import these functions; neither re-implements them. All randomness of an
episode is drawn up front into one row of uniforms (:class:`EpisodeNoise`), so episode ``i``
sees the same placement, target moves, detection draws and sensor noise in either world, under
any strategy and in any batch size: common random numbers by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
from scipy.special import ndtri

from . import kernel_cache
from .params import TargetSpeed, TaskParams

TRACKER, TARGET = 0, 1


# Column layout of one episode's row of uniforms.
_PLACE = 5  # range, bearing, tracker heading, target heading, target speed
_PER_STEP = 10
(
    _CHANGE,
    _TURN,
    _SPEED,
    _DETECT,
    _RANGE_N,
    _BEAR_N,
    _BEAR_E,
    _HEAD_N,
    _HEAD_E,
    _TSPEED_N,
) = range(_PER_STEP)


_NORMAL = (_SPEED, _RANGE_N, _BEAR_N, _HEAD_N, _TSPEED_N)


class EpisodeNoise:
    """All random draws of a batch of episodes: row ``i`` of ``u`` is episode ``i``'s uniforms.

    The per-step draws are kept step-major and contiguous, with the Gaussian ones already
    transformed, because the episode loop reads them once per step for the whole batch. A batch
    that plays the same episodes several times (one group per strategy) shares one copy of the
    draws and indexes it through ``rows``.
    """

    def __init__(self, u: np.ndarray, steps: np.ndarray | None = None, rows: np.ndarray | None = None) -> None:
        self._u = u
        if steps is None:
            n = u.shape[0]
            steps = (
                u[:, _PLACE:].reshape(n, (u.shape[1] - _PLACE) // _PER_STEP, _PER_STEP).transpose(1, 2, 0).copy()
            )  # (T, k, N); a copy
            steps[:, _NORMAL, :] = ndtri(steps[:, _NORMAL, :])
        self._steps = steps
        self.rows = np.arange(u.shape[0]) if rows is None else np.asarray(rows, np.int64)

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def u(self) -> np.ndarray:
        return self._u[self.rows]

    @property
    def steps(self) -> np.ndarray:
        """(T, k, episodes drawn): draw ``k`` of step ``t`` (standard normal where Gaussian); index with ``rows``."""
        return self._steps

    def subset(self, idx: np.ndarray | slice) -> EpisodeNoise:
        return EpisodeNoise(self._u, self._steps, self.rows[idx])

    def repeat(self, groups: int) -> EpisodeNoise:
        """The same episodes for each of ``groups`` strategies (group-major order)."""
        return EpisodeNoise(self._u, self._steps, np.tile(self.rows, groups))


def noise_width(steps: int) -> int:
    """Uniforms per episode of ``steps`` steps: a row of ``EpisodeNoise.u``."""
    return _PLACE + steps * _PER_STEP


def noise_bytes(episodes: int, steps: int) -> float:
    """Memory for the draws of ``episodes`` episodes (the uniforms and their step-major copy)."""
    return float(episodes) * noise_width(steps) * 8 * 2


def draw_noise(rng: np.random.Generator, n: int, steps: int) -> EpisodeNoise:
    """Draw ``n`` episodes' worth of randomness; row ``i`` does not depend on ``n``."""
    u = rng.random((n, noise_width(steps)))
    np.clip(u, 1e-12, 1.0 - 1e-12, out=u)
    return EpisodeNoise(u)


_TWO_PI = 2.0 * np.pi
kernel_cache.register()  # before the first kernel: a cached kernel is keyed on every kernel source, not its own file
jit = numba.njit(cache=True, nogil=True, fastmath=False)
inline = numba.njit(cache=True, nogil=True, fastmath=False, inline="always")  # small kernels in hot loops


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Map angles to [-pi, pi] (rounding is several times faster than a modulo)."""
    a = np.asarray(a, dtype=float)
    out = np.empty(a.shape)  # C order, as a.reshape(-1) reads
    _wrap_into(a.reshape(-1), out.reshape(-1))
    return out


@jit
def _wrap_into(a, out):
    for i in range(a.shape[0]):
        out[i] = wrap_round(a[i])


@jit
def wrap_round(a: float) -> float:
    """:func:`wrap_angle` for one angle."""
    return a - _TWO_PI * np.round(a * (1.0 / _TWO_PI))


@jit
def tracker_heading(heading: float, turn: float) -> float:
    """The heading the tracker's relative turn commands: the one copy of that equation, for the episode loop,
    the compiled playout and the replay of logged episodes alike."""
    return wrap_round(heading + turn)


def tracker_headings(heading: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """:func:`tracker_heading` over arrays: :func:`wrap_angle` applies the same ``wrap_round`` to each sum."""
    return wrap_angle(np.add(heading, turn))


@jit
def wrap(a: float) -> float:
    """Scalar wrap to [-pi, pi]; angles here are rarely more than a turn off, so loop."""
    if abs(a) > 64.0:
        a -= _TWO_PI * np.round(a / _TWO_PI)
    while a > np.pi:
        a -= _TWO_PI
    while a < -np.pi:
        a += _TWO_PI
    return a


@dataclass
class Placement:
    """Initial positions, headings and speeds of both agents, shape (2, N, ...)."""

    pos: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    rows: np.ndarray | None = None  # the episodes' draws (``EpisodeNoise.rows``): the same row, the same episode


def place(task: TaskParams, speed: TargetSpeed, noise: EpisodeNoise) -> Placement:
    """Random placement: target at range U[min, max] on a random bearing, random headings."""
    u = noise._u[noise.rows, :_PLACE]
    n = noise.n
    rng_ = task.placement_min + (task.placement_max - task.placement_min) * u[:, 0]
    bearing = 2.0 * np.pi * u[:, 1]
    pos = np.zeros((2, n, 2))
    pos[TARGET, :, 0] = rng_ * np.cos(bearing)
    pos[TARGET, :, 1] = rng_ * np.sin(bearing)
    heading = np.stack([2.0 * np.pi * u[:, 2], 2.0 * np.pi * u[:, 3]]) - np.pi
    v0 = np.maximum(speed.mean + speed.sd * ndtri(u[:, 4]), 0.0)
    return Placement(pos=pos, heading=heading, speed=np.stack([np.zeros(n), v0]), rows=noise.rows)


# The task's constants as one float vector, for the compiled kernels.
(
    P_TRACK,
    P_SENSOR,
    P_RADIUS,
    P_P0,
    P_VMAX,
    P_FLEE,
    P_CHANGE,
    P_MAXTURN,
    P_FULL,
    P_RANGE_SD,
    P_SPEED_SD,
    P_ANGLE_SD,
    P_SECTOR,
    P_FLOOR,
) = range(14)


@lru_cache(maxsize=64)
def constants(task: TaskParams) -> np.ndarray:
    s = task.sensors
    return np.array(
        [
            task.tracking_distance,
            task.sensor_range,
            task.detection_radius,
            task.detection_p0,
            task.tracker_max_speed,
            task.flee_speed,
            task.target_change_p,
            np.deg2rad(task.target_max_turn_deg),
            task.full_payoff_fraction,
            s.range_rel_sd,
            s.speed_rel_sd,
            np.deg2rad(s.angle_sd_deg),
            s.sector_error_p,
            task.detection_floor,
        ]
    )


@jit
def target_command(c, mean, sd, z, rows, t, cmd_h, cmd_s, detected, pos, drawn):
    """The target's behaviour policy, in place (see :func:`target_one`); ``drawn`` marks the
    episodes that drew a new speed."""
    for i in range(cmd_h.shape[1]):
        r = rows[i]
        cmd_h[TARGET, i], cmd_s[TARGET, i], drawn[i] = target_at(
            c, mean, sd, detected[i], pos[TARGET, i, 0] - pos[TRACKER, i, 0], pos[TARGET, i, 1] - pos[TRACKER, i, 1],
            cmd_h[TARGET, i], cmd_s[TARGET, i], z, t, r,
        )  # fmt: skip


@jit
def target_at(c: np.ndarray, mean: float, sd: float, detected: bool, dx: float, dy: float, cmd_h: float, cmd_s: float,
              z: np.ndarray, t: int, r: int) -> tuple[float, float, bool]:  # fmt: skip
    """:func:`target_one` on episode row ``r``'s draws of step ``t``: the one way any loop reads them."""
    return target_one(c, mean, sd, detected, dx, dy, cmd_h, cmd_s, z[t, _CHANGE, r], z[t, _TURN, r], z[t, _SPEED, r])


@jit
def target_one(c: np.ndarray, mean: float, sd: float, detected: bool, dx: float, dy: float, cmd_h: float, cmd_s: float,
               z_change: float, z_turn: float, z_speed: float) -> tuple[float, float, bool]:  # fmt: skip
    """One target's command, given where it is from the tracker (dx, dy): flight once detected;
    else a random walk: with probability ``change_p`` a new heading (current +- up to
    ``max_turn``) and a new speed from N(mean, sd), clipped at 0. Returns (heading, speed, drawn).

    Scalars in and out (as every ``*_one`` kernel): the batched loops and the learner's fused
    playout (``agents.playout``) share this one copy."""
    if detected:
        return np.arctan2(dy, dx), c[P_FLEE], False
    if z_change < c[P_CHANGE]:
        return wrap(cmd_h + c[P_MAXTURN] * (2.0 * z_turn - 1.0)), max(mean + sd * z_speed, 0.0), True
    return cmd_h, cmd_s, False


@jit
def detect_and_track(c, z, rows, t, pos, tracker_speed, detected, detected_at, tracked):
    """After the move: detection and tracking (see :func:`detect_one`)."""
    for i in range(pos.shape[1]):
        was = detected[i]
        detected[i], tracked[i, t] = detect_one(c, pos[TARGET, i, 0] - pos[TRACKER, i, 0],
                                                pos[TARGET, i, 1] - pos[TRACKER, i, 1], tracker_speed[i], was,
                                                z[t, _DETECT, rows[i]])  # fmt: skip
        if detected[i] and not was:
            detected_at[i] = t


@jit
def detect_one(c: np.ndarray, dx: float, dy: float, tracker_speed: float, detected: bool, z_detect: float) -> tuple[bool, bool]:
    """Detection inside the radius with p = p0 (1 - d/R) (f + (1 - f) v / v_max), f the floor a
    motionless tracker keeps; tracking within the tracking distance. Returns (detected, tracked)."""
    d = np.sqrt(dx * dx + dy * dy)
    if not detected:
        close = min(max(1.0 - d / c[P_RADIUS], 0.0), 1.0)
        moving = min(max(tracker_speed / c[P_VMAX], 0.0), 1.0)
        p = c[P_P0] * close * (c[P_FLOOR] + (1.0 - c[P_FLOOR]) * moving)
        detected = z_detect < p
    return detected, d <= c[P_TRACK]


def payoff(task: TaskParams, tracked: np.ndarray) -> np.ndarray:
    """1 if tracked for at least the full-payoff fraction of steps, else the fraction tracked."""
    frac = tracked.mean(axis=-1)
    return np.where(frac >= task.full_payoff_fraction - 1e-9, 1.0, frac)


R_RANGE, R_BEARING, R_HEADING, R_SPEED = range(4)


@jit
def _noisy_angle(c, zn, ze, base):
    a = base + c[P_ANGLE_SD] * zn
    if ze < 0.5 * c[P_SECTOR]:
        a -= np.pi / 4.0
    elif ze < c[P_SECTOR]:
        a += np.pi / 4.0
    return wrap(a)


@jit
def read_sensors(c, z, rows, t, pos, heading, target_speed, bias, out):
    """Raw, noisy readings at the start of step ``t`` into ``out`` (4, N) (see :func:`read_one`)."""
    for i in range(pos.shape[1]):
        r = rows[i]
        out[R_RANGE, i], out[R_BEARING, i], out[R_HEADING, i], out[R_SPEED, i] = read_one(
            c, pos[TARGET, i, 0] - pos[TRACKER, i, 0], pos[TARGET, i, 1] - pos[TRACKER, i, 1], heading[TRACKER, i],
            heading[TARGET, i], target_speed[i], bias, z[t, _RANGE_N, r], z[t, _BEAR_N, r], z[t, _BEAR_E, r],
            z[t, _HEAD_N, r], z[t, _HEAD_E, r], z[t, _TSPEED_N, r],
        )  # fmt: skip


@jit
def read_one(c: np.ndarray, dx: float, dy: float, tracker_heading: float, target_heading: float, target_speed: float,
             bias: float, z_range: float, z_bn: float, z_be: float, z_hn: float, z_he: float,
             z_speed: float) -> tuple[float, float, float, float]:  # fmt: skip
    """One tracker's raw, noisy readings: range (inf beyond the sensor range), bearing and relative
    heading (radians, counter-clockwise), target speed."""
    d = np.sqrt(dx * dx + dy * dy)
    rng_ = np.inf if d >= c[P_SENSOR] else max(d * (1.0 + c[P_RANGE_SD] * z_range) + bias, 0.0)
    bearing = _noisy_angle(c, z_bn, z_be, np.arctan2(dy, dx) - tracker_heading)
    heading = _noisy_angle(c, z_hn, z_he, target_heading - tracker_heading)
    return rng_, bearing, heading, max(target_speed * (1.0 + c[P_SPEED_SD] * z_speed), 0.0)


@dataclass
class Readings:
    """Raw, noisy readings of the tracker's sensors (continuous; the agent makes them coarse).

    ``values`` is (4, N): range, bearing, relative heading, target speed (rows ``R_*``).
    """

    t: int
    values: np.ndarray

    @property
    def range(self) -> np.ndarray:
        return self.values[R_RANGE]

    @property
    def bearing(self) -> np.ndarray:
        return self.values[R_BEARING]

    @property
    def heading(self) -> np.ndarray:
        return self.values[R_HEADING]

    @property
    def speed(self) -> np.ndarray:
        return self.values[R_SPEED]
