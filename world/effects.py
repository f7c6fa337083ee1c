"""The catalogue of effects that separate the physics world from the plain kinematic model.

Each effect exists twice: as physics in the physics world (``world.physics``) and as a fit-able
extension of the kinematic model (``world.model``). Both read the same parameter classes, so a
fitted extension can be compared directly with the physics setting it approximates.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .fields import bounded


@dataclass(frozen=True)
class Current:
    """The water's velocity, in distance per step. In the physics world it moves the bodies through their
    hydrodynamic forces, and may vary in space (shear, a vortex); the model's extension is uniform."""

    velocity: tuple[float, float] = bounded((0.0, 0.0), -1000.0, 1000.0, doc="[vx, vy] per step")
    shear: float = bounded(0.0, -1.0, 1.0, doc="extra x-velocity per unit of y, per step")
    vortex_speed: float = bounded(0.0, -1000.0, 1000.0, doc="counter-clockwise, at the radius")
    vortex_radius: float = bounded(1000.0, 1.0, 1e5, doc="solid core inside, 1/r outside")
    vortex_center: tuple[float, float] = bounded((0.0, 0.0), -1e5, 1e5)

    @property
    def uniform(self) -> bool:
        return self.shear == 0.0 and self.vortex_speed == 0.0


@dataclass(frozen=True)
class Drag:
    """The fraction of (water-relative) velocity lost per step. In the model, a velocity decay; in the physics
    world, extra hull drag (a force of mass x -ln(1 - coefficient) per unit speed) that the boat's
    autopilot then fights, so top speed falls and the response slows."""

    coefficient: float = bounded(0.0, 0.0, 0.9)


@dataclass(frozen=True)
class ActuationDelay:
    """The tracker's commands take effect ``steps`` decision steps late."""

    steps: int = bounded(0, 0, 10)


@dataclass(frozen=True)
class LateralSlip:
    """The fraction of sideways velocity kept per step (0 = the body never slides). On the boat: less keel,
    its sway drag scaled by 1 - slip."""

    slip: float = bounded(0.0, 0.0, 0.99)


@dataclass(frozen=True)
class SensorBias:
    """The range sensor reads the true range plus ``range``."""

    range: float = bounded(0.0, -1500.0, 1500.0)


@dataclass(frozen=True)
class SpeedLag:
    """Speed follows the command as a first-order lag (time constants in decision steps)."""

    tracker: float = bounded(0.0, 0.0, 20.0)
    target: float = bounded(0.0, 0.0, 20.0)


@dataclass(frozen=True)
class TurnRateLimit:
    """The heading changes by at most this many degrees per decision step."""

    tracker_deg: float = bounded(180.0, 1.0, 180.0)
    target_deg: float = bounded(180.0, 1.0, 180.0)


NO_BOUND = "at its maximum: no bound"


@dataclass(frozen=True)
class AccelerationLimit:
    """Speeding up is bounded by min(accel, power / speed), slowing down by ``brake`` (distance per step^2):
    what a thrust and a power limit look like kinematically, without a mass or a force. A value at its
    maximum is no bound."""

    tracker: float = bounded(1e4, 1.0, 1e4, doc="from rest; " + NO_BOUND)
    tracker_power: float = bounded(1e7, 1.0, 1e7, doc="accel x speed <= this")
    tracker_brake: float = bounded(1e4, 1.0, 1e4)
    target: float = bounded(1e4, 1.0, 1e4)
    target_power: float = bounded(1e7, 1.0, 1e7)
    target_brake: float = bounded(1e4, 1.0, 1e4)


@dataclass(frozen=True)
class TurnAcceleration:
    """The turn rate changes by at most this many degrees per step, per step: a turn takes time to start
    and to stop (angular inertia, kinematically; the heading brakes in time to stop on the command)."""

    tracker_deg: float = bounded(1e3, 1.0, 1e3, doc=NO_BOUND)
    target_deg: float = bounded(1e3, 1.0, 1e3)


@dataclass(frozen=True)
class SpeedTurnLimit:
    """The turn rate is at most this many degrees per step per 100 units of forward speed: no way, no turn
    (a rudder's authority, kinematically). The turn-rate limit still caps it."""

    tracker_deg: float = bounded(200.0, 0.1, 200.0, doc=NO_BOUND)
    target_deg: float = bounded(200.0, 0.1, 200.0)


@dataclass(frozen=True)
class LagBySpeed:
    """The speed lag's time constant grows by this many steps per 1000 units of forward speed (negative:
    shrinks), and stays at least 0: how a drag that grows with speed shows in the response, kinematically."""

    tracker: float = bounded(0.0, -5.0, 20.0)
    target: float = bounded(0.0, -5.0, 20.0)


def bound(value: float, cls: type, name: str) -> float:
    """A bound of an actuator effect, infinite at its field's maximum (there, the effect is absent)."""
    top = next(f for f in fields(cls) if f.name == name).metadata["max"]
    return np.inf if value >= top else float(value)


@dataclass(frozen=True)
class Effects:
    """Optional effects of the physics world (``world.physics.effects``); ``None`` = off."""

    current: Current | None = None
    drag: Drag | None = None
    actuation_delay: ActuationDelay | None = None
    lateral_slip: LateralSlip | None = None
    sensor_bias: SensorBias | None = None

    def active(self) -> list[str]:
        return [f.name for f in fields(self) if getattr(self, f.name) is not None]


@dataclass(frozen=True)
class Extensions(Effects):
    """Extensions of the kinematic model (``world.model.extensions``): the catalogue, the ideal vehicle's
    lag and turn-rate limit, and the actuator effects a vehicle made of forces shows (:data:`ACTUATOR`)."""

    speed_lag: SpeedLag | None = None
    turn_rate_limit: TurnRateLimit | None = None
    acceleration_limit: AccelerationLimit | None = None
    turn_acceleration: TurnAcceleration | None = None
    speed_turn_limit: SpeedTurnLimit | None = None
    lag_by_speed: LagBySpeed | None = None

    def __post_init__(self) -> None:
        if self.current is not None and not self.current.uniform:
            raise ValueError("current: the model's current is uniform; shear and vortex_speed are physics only")


CATALOGUE: dict[str, type] = {
    "speed_lag": SpeedLag,
    "turn_rate_limit": TurnRateLimit,
    "drag": Drag,
    "current": Current,
    "actuation_delay": ActuationDelay,
    "lateral_slip": LateralSlip,
    "sensor_bias": SensorBias,
    "acceleration_limit": AccelerationLimit,
    "turn_acceleration": TurnAcceleration,
    "speed_turn_limit": SpeedTurnLimit,
    "lag_by_speed": LagBySpeed,
}
CANDIDATES = tuple(CATALOGUE)  # what a diagnosis may name, in the fits' order
ACTUATOR = ("acceleration_limit", "turn_acceleration", "speed_turn_limit", "lag_by_speed")  # model only: what the
# boat's thrust, power, inertia and rudder look like kinematically


def current_velocity(effects: Effects) -> np.ndarray:
    """The drift velocity as a 2-vector (zero when the effect is off)."""
    if effects.current is None:
        return np.zeros(2)
    return np.asarray(effects.current.velocity, dtype=float)


def drag_keep(effects: Effects, dt: float) -> float:
    """The fraction of velocity that drag leaves after ``dt`` steps."""
    return 1.0 if effects.drag is None else (1.0 - effects.drag.coefficient) ** dt


def slip_keep(effects: Effects, dt: float) -> float:
    """The fraction of sideways velocity kept after ``dt`` steps."""
    return 0.0 if effects.lateral_slip is None else effects.lateral_slip.slip**dt


def delay_steps(effects: Effects) -> int:
    return 0 if effects.actuation_delay is None else effects.actuation_delay.steps


def range_bias(effects: Effects) -> float:
    return 0.0 if effects.sensor_bias is None else effects.sensor_bias.range
