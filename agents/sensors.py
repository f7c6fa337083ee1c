"""The tracker's coarse sensors: raw readings from the world, binned into small integer scales.

A rule condition is an interval over one of these scales, in the scale's own steps; cyclic
scales (bearing, heading) may wrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.task import R_BEARING, R_HEADING, R_RANGE, R_SPEED, Readings, jit

TURNS_DEG = (-90.0, -45.0, -20.0, 0.0, 20.0, 45.0, 90.0)
SPEEDS = (0.0, 150.0, 300.0, 450.0, 600.0)
STRAIGHT = TURNS_DEG.index(0.0)


@dataclass(frozen=True)
class Sensor:
    """One coarse sensor: ``size`` values; value ``i`` means ``offset + i * step`` in world units."""

    name: str
    size: int
    step: float
    offset: float = 0.0
    cyclic: bool = False
    unit: str = ""
    values: tuple[float, ...] | None = None  # for scales that are not evenly spaced

    def value(self, i: int) -> float:
        return self.values[i] if self.values else self.offset + i * self.step

    def index(self, v: float) -> int:
        """The bin of a world-unit value; raises ValueError for a value off the scale."""
        try:
            v = float(v)
        except (OverflowError, TypeError, ValueError):
            raise ValueError("allowed: finite numbers on the sensor's scale") from None
        if not np.isfinite(v) or abs(v) > 1e9:
            raise ValueError("allowed: finite numbers on the sensor's scale")
        if self.cyclic and not -360.0 <= v <= 360.0:
            raise ValueError("allowed: -360 to 360 degrees")
        if self.values:
            if v not in self.values:
                raise ValueError(f"allowed: {list(self.values)}")
            return self.values.index(v)
        x = (v - self.offset) / self.step
        i = int(round(x))
        if abs(x - i) > 1e-6:
            raise ValueError(f"allowed: multiples of {self.step:g}")
        if self.cyclic:
            return i % self.size
        if not 0 <= i < self.size:
            raise ValueError(f"allowed: {self.value(0):g} to {self.value(self.size - 1):g}")
        return i


SENSORS: tuple[Sensor, ...] = (
    Sensor("time", 20, 1.0, unit="step"),
    Sensor(
        "last_turn",
        len(TURNS_DEG),
        1.0,
        values=TURNS_DEG,
        unit="deg of the last turn; positive = counter-clockwise (left)",
    ),
    Sensor("bearing", 8, 45.0, cyclic=True, unit="deg, counter-clockwise from ahead"),
    Sensor("heading", 8, 45.0, cyclic=True, unit="deg, target heading relative to own"),
    Sensor("speed", 21, 50.0, unit="target speed; top bin = 1000 and above"),
    Sensor("range", 13, 250.0, unit="distance; top bin (3000) = out of range"),
)
SENSOR_INDEX = {s.name: k for k, s in enumerate(SENSORS)}
N_SENSORS = len(SENSORS)


# The speed's and the range's scales: (step, top bin) each, for :func:`coarse_one`.
BINS = np.array([[SENSORS[4].step, SENSORS[4].size - 1], [SENSORS[5].step, SENSORS[5].size - 1]], dtype=float)


@jit
def sector_one(a: float) -> int:
    """Eight 45-degree sectors centred on 0 (ahead), counter-clockwise."""
    return (int(np.floor(a / (np.pi / 4.0) + 0.5)) % 8 + 8) % 8


@jit
def coarse_one(readings: np.ndarray, i: int, bins: np.ndarray) -> tuple[int, int, int, int]:
    """Episode ``i``'s bearing, heading, speed and range values on the rules' scales, from the raw ``readings``
    (``world.task.R_*`` rows): the one binning every loop uses. Out of range (inf) reads as the top bin."""
    speed = int(min(readings[R_SPEED, i] / bins[0, 0], bins[0, 1]))
    distance = int(min(readings[R_RANGE, i] / bins[1, 0], bins[1, 1]))
    return sector_one(readings[R_BEARING, i]), sector_one(readings[R_HEADING, i]), speed, distance


@jit
def _coarse_all(readings, t_value, last_turn, bins, out):
    for i in range(out.shape[1]):
        out[0, i], out[1, i] = t_value, last_turn[i]
        out[2, i], out[3, i], out[4, i], out[5, i] = coarse_one(readings, i, bins)


def time_value(t: int, steps: int) -> int:
    """The coarse time sensor's value at step ``t`` of an episode of ``steps`` steps."""
    size = SENSORS[0].size
    return t * size // max(steps, size)


def discretise(readings: Readings, last_turn: np.ndarray, steps: int) -> np.ndarray:
    """The (6, N) integer sensor values the rules see."""
    out = np.empty((N_SENSORS, readings.values.shape[1]), dtype=np.int64)
    _coarse_all(readings.values, time_value(readings.t, steps), np.asarray(last_turn, np.int64), BINS, out)
    return out
