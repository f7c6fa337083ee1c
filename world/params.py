"""The world's parameters, apart from its equations: the task's constants, the vehicles, the obstacles, the
physics world's and the model's settings. Frozen dataclasses whose field metadata is the scenario schema's
ranges; this module imports no numba and no pymunk, so reading a scenario loads no kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

from .effects import Effects, Extensions
from .fields import bounded, one_of
from .residual_terms import Residual

MAX_OBSTACLES = 1000
VEHICLES = ("boat", "ideal")


@dataclass(frozen=True)
class TargetSpeed:
    """The monitored parameters: the target's speed is drawn from N(mean, sd), clipped at 0."""

    mean: float = bounded(250.0, 0.0, 2000.0)
    sd: float = bounded(33.3, 0.0, 1000.0)


@dataclass(frozen=True)
class SensorNoise:
    """Noise of the tracker's raw readings, before the agent makes them coarse."""

    range_rel_sd: float = bounded(0.03, 0.0, 1.0)
    speed_rel_sd: float = bounded(0.03, 0.0, 1.0)
    angle_sd_deg: float = bounded(3.0, 0.0, 90.0)
    sector_error_p: float = bounded(0.05, 0.0, 1.0)


@dataclass(frozen=True)
class TaskParams:
    """Constants of the task (DESIGN.md section 3); the scenario YAML says why each value."""

    steps: int = bounded(20, 1, 200)
    tracking_distance: float = bounded(1500.0, 1.0, 1e5)
    sensor_range: float = bounded(3000.0, 1.0, 1e5)
    placement_min: float = bounded(500.0, 0.0, 1e5)
    placement_max: float = bounded(1500.0, 0.0, 1e5)
    detection_radius: float = bounded(1000.0, 1.0, 1e5)
    detection_p0: float = bounded(1.0, 0.0, 1.0)
    detection_floor: float = bounded(0.0, 0.0, 1.0, doc="share of p a still tracker keeps")
    tracker_max_speed: float = bounded(600.0, 1.0, 1e4)
    flee_speed: float = bounded(900.0, 0.0, 1e4)
    target_change_p: float = bounded(0.3, 0.0, 1.0)
    target_max_turn_deg: float = bounded(90.0, 0.0, 180.0)
    full_payoff_fraction: float = bounded(0.75, 0.0, 1.0)
    sensors: SensorNoise = SensorNoise()


@dataclass(frozen=True)
class BoatParams:
    """One boat. Time is in decision steps, distance in task units, so a force is mass x distance / step^2."""

    mass: float = bounded(1.0, 1e-3, 1e6)
    moment: float = bounded(1.0, 1e-3, 1e6, doc="angular inertia")
    max_thrust: float = bounded(400.0, 1e-3, 1e9, doc="force limit")
    max_power: float = bounded(2.2e5, 1e-3, 1e12, doc="thrust x forward speed <= this")
    reverse: float = bounded(0.5, 0.0, 1.0, doc="share of thrust and power astern")
    surge_linear: float = bounded(0.2, 0.0, 1e4, doc="drag force per unit speed")
    surge_quadratic: float = bounded(6.0e-4, 0.0, 1e2, doc="per unit speed squared")
    sway_linear: float = bounded(6.0, 0.0, 1e5, doc="the keel's grip")
    sway_quadratic: float = bounded(0.02, 0.0, 1e3)
    yaw_linear: float = bounded(4.0, 0.0, 1e5, doc="torque per rad/step")
    yaw_quadratic: float = bounded(2.0, 0.0, 1e5)
    rudder_gain: float = bounded(0.042, 0.0, 1e4, doc="torque per unit forward speed per rad")
    max_rudder_deg: float = bounded(35.0, 0.0, 90.0)
    speed_gain: float = bounded(1.2, 0.0, 1e3, doc="autopilot: per step")
    heading_gain: float = bounded(30.0, 0.0, 1e4, doc="autopilot: per step^2")
    rate_gain: float = bounded(7.0, 0.0, 1e3, doc="autopilot: per step")


@dataclass(frozen=True)
class BoatPair:
    tracker: BoatParams = BoatParams()
    target: BoatParams = BoatParams(max_thrust=1600.0, max_power=6.0e5, surge_quadratic=4.0e-4, rudder_gain=0.03, speed_gain=2.5)


@dataclass(frozen=True)
class BodyParams:
    """One agent's body and actuators. Time is in decision steps, distance in task units."""

    mass: float = bounded(1.0, 1e-3, 1e6)
    moment: float = bounded(1.0, 1e-3, 1e6)
    max_thrust: float = bounded(700.0, 0.0, 1e9, doc="force; accel = thrust / mass")
    max_torque: float = bounded(60.0, 0.0, 1e9, doc="rad/step^2 times moment")
    speed_time_constant: float = bounded(1.0, 0.0, 20.0)
    max_turn_rate_deg: float = bounded(45.0, 1.0, 3600.0)


@dataclass(frozen=True)
class IdealPair:
    tracker: BodyParams = BodyParams()
    target: BodyParams = BodyParams(max_thrust=1400.0, speed_time_constant=0.5, max_turn_rate_deg=60.0)


@dataclass(frozen=True)
class Rock:
    x: float = bounded(0.0, -1e5, 1e5)
    y: float = bounded(0.0, -1e5, 1e5)
    radius: float = bounded(200.0, 1.0, 1e5)


@dataclass(frozen=True)
class Shore:
    """A straight shore: a segment from ``start`` to ``end`` with a half-thickness ``radius``."""

    start: tuple[float, float] = bounded((-3000.0, 2500.0), -1e5, 1e5)
    end: tuple[float, float] = bounded((3000.0, 2500.0), -1e5, 1e5)
    radius: float = bounded(150.0, 1.0, 1e5)


@dataclass(frozen=True)
class Obstacles:
    rocks: tuple[Rock, ...] = ()
    shores: tuple[Shore, ...] = ()
    agent_radius: float = bounded(20.0, 1.0, 1000.0, doc="each agent's collision circle")
    friction: float = bounded(0.5, 0.0, 10.0, doc="0 slides freely along a rock")

    def __post_init__(self) -> None:
        if len(self.rocks) + len(self.shores) > MAX_OBSTACLES:
            raise ValueError(f"at most {MAX_OBSTACLES} rocks and shores, got {len(self.rocks) + len(self.shores)}")

    @property
    def any(self) -> bool:
        return bool(self.rocks or self.shores)

    def check_speed(self, fastest: float, substeps: int) -> str | None:
        """Why an agent at ``fastest`` per step could pass through an obstacle in one sub-step, or ``None``.

        Chipmunk has no continuous collision: a body must not move a whole obstacle's depth in a sub-step."""
        travel = fastest / substeps
        for kind, items in (("rocks", self.rocks), ("shores", self.shores)):
            for i, o in enumerate(items):
                if o.radius + self.agent_radius <= travel:
                    return (f"{kind}[{i}].radius: {o.radius:g} plus agent_radius {self.agent_radius:g} is within one "
                            f"sub-step's travel ({travel:g} at {fastest:g} per step); allowed: more than "
                            f"{travel - self.agent_radius:g}, or more substeps")  # fmt: skip
        return None


@dataclass(frozen=True)
class PhysicsParams:
    vehicle: str = one_of("boat", VEHICLES)
    substeps: int = bounded(8, 1, 100)
    boat: BoatPair = BoatPair()
    ideal: IdealPair = IdealPair()
    effects: Effects = Effects()
    obstacles: Obstacles = Obstacles()


@dataclass(frozen=True)
class ModelParams:
    extensions: Extensions = Extensions()
    substeps: int = bounded(8, 1, 50, doc="used only with extensions")
    residual: Residual = Residual()
