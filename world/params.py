"""The world's parameters, apart from its equations: the task's constants, the vehicles, the obstacles, the
physics world's and the model's settings. Frozen dataclasses whose field metadata is the scenario schema's
ranges; this module imports no numba and no pymunk, so reading a scenario loads no kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .effects import Effects, Extensions
from .residual_terms import Residual

MAX_OBSTACLES = 1000
VEHICLES = ("boat", "ideal")


@dataclass(frozen=True)
class TargetSpeed:
    """The monitored parameters: the target's speed is drawn from N(mean, sd), clipped at 0."""

    mean: float = field(default=250.0, metadata={"min": 0.0, "max": 2000.0})
    sd: float = field(default=33.3, metadata={"min": 0.0, "max": 1000.0})


@dataclass(frozen=True)
class SensorNoise:
    """Noise of the tracker's raw readings, before the agent makes them coarse."""

    range_rel_sd: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})
    speed_rel_sd: float = field(default=0.03, metadata={"min": 0.0, "max": 1.0})
    angle_sd_deg: float = field(default=3.0, metadata={"min": 0.0, "max": 90.0})
    sector_error_p: float = field(default=0.05, metadata={"min": 0.0, "max": 1.0})


@dataclass(frozen=True)
class TaskParams:
    """Constants of the task (DESIGN.md section 3); the scenario YAML says why each value."""

    steps: int = field(default=20, metadata={"min": 1, "max": 200})
    tracking_distance: float = field(default=1500.0, metadata={"min": 1.0, "max": 1e5})
    sensor_range: float = field(default=3000.0, metadata={"min": 1.0, "max": 1e5})
    placement_min: float = field(default=500.0, metadata={"min": 0.0, "max": 1e5})
    placement_max: float = field(default=1500.0, metadata={"min": 0.0, "max": 1e5})
    detection_radius: float = field(default=1000.0, metadata={"min": 1.0, "max": 1e5})
    detection_p0: float = field(default=1.0, metadata={"min": 0.0, "max": 1.0})
    detection_floor: float = field(default=0.0, metadata={"min": 0.0, "max": 1.0, "doc": "share of p a still tracker keeps"})
    tracker_max_speed: float = field(default=600.0, metadata={"min": 1.0, "max": 1e4})
    flee_speed: float = field(default=900.0, metadata={"min": 0.0, "max": 1e4})
    target_change_p: float = field(default=0.3, metadata={"min": 0.0, "max": 1.0})
    target_max_turn_deg: float = field(default=90.0, metadata={"min": 0.0, "max": 180.0})
    full_payoff_fraction: float = field(default=0.75, metadata={"min": 0.0, "max": 1.0})
    sensors: SensorNoise = SensorNoise()


@dataclass(frozen=True)
class BoatParams:
    """One boat. Time is in decision steps, distance in task units, so a force is mass x distance / step^2."""

    mass: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6})
    moment: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6, "doc": "angular inertia"})
    max_thrust: float = field(default=400.0, metadata={"min": 1e-3, "max": 1e9, "doc": "force limit"})
    max_power: float = field(default=2.2e5, metadata={"min": 1e-3, "max": 1e12, "doc": "thrust x forward speed <= this"})
    reverse: float = field(default=0.5, metadata={"min": 0.0, "max": 1.0, "doc": "share of thrust and power astern"})
    surge_linear: float = field(default=0.2, metadata={"min": 0.0, "max": 1e4, "doc": "drag force per unit speed"})
    surge_quadratic: float = field(default=6.0e-4, metadata={"min": 0.0, "max": 1e2, "doc": "per unit speed squared"})
    sway_linear: float = field(default=6.0, metadata={"min": 0.0, "max": 1e5, "doc": "the keel's grip"})
    sway_quadratic: float = field(default=0.02, metadata={"min": 0.0, "max": 1e3})
    yaw_linear: float = field(default=4.0, metadata={"min": 0.0, "max": 1e5, "doc": "torque per rad/step"})
    yaw_quadratic: float = field(default=2.0, metadata={"min": 0.0, "max": 1e5})
    rudder_gain: float = field(default=0.042, metadata={"min": 0.0, "max": 1e4, "doc": "torque per unit forward speed per rad"})
    max_rudder_deg: float = field(default=35.0, metadata={"min": 0.0, "max": 90.0})
    speed_gain: float = field(default=1.2, metadata={"min": 0.0, "max": 1e3, "doc": "autopilot: per step"})
    heading_gain: float = field(default=30.0, metadata={"min": 0.0, "max": 1e4, "doc": "autopilot: per step^2"})
    rate_gain: float = field(default=7.0, metadata={"min": 0.0, "max": 1e3, "doc": "autopilot: per step"})


@dataclass(frozen=True)
class BoatPair:
    tracker: BoatParams = BoatParams()
    target: BoatParams = BoatParams(max_thrust=1600.0, max_power=6.0e5, surge_quadratic=4.0e-4, rudder_gain=0.03, speed_gain=2.5)


@dataclass(frozen=True)
class BodyParams:
    """One agent's body and actuators. Time is in decision steps, distance in task units."""

    mass: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6})
    moment: float = field(default=1.0, metadata={"min": 1e-3, "max": 1e6})
    max_thrust: float = field(default=700.0, metadata={"min": 0.0, "max": 1e9, "doc": "force; accel = thrust / mass"})
    max_torque: float = field(default=60.0, metadata={"min": 0.0, "max": 1e9, "doc": "rad/step^2 times moment"})
    speed_time_constant: float = field(default=1.0, metadata={"min": 0.0, "max": 20.0})
    max_turn_rate_deg: float = field(default=45.0, metadata={"min": 1.0, "max": 3600.0})


@dataclass(frozen=True)
class IdealPair:
    tracker: BodyParams = BodyParams()
    target: BodyParams = BodyParams(max_thrust=1400.0, speed_time_constant=0.5, max_turn_rate_deg=60.0)


@dataclass(frozen=True)
class Rock:
    x: float = field(default=0.0, metadata={"min": -1e5, "max": 1e5})
    y: float = field(default=0.0, metadata={"min": -1e5, "max": 1e5})
    radius: float = field(default=200.0, metadata={"min": 1.0, "max": 1e5})


@dataclass(frozen=True)
class Shore:
    """A straight shore: a segment from ``start`` to ``end`` with a half-thickness ``radius``."""

    start: tuple[float, float] = field(default=(-3000.0, 2500.0), metadata={"min": -1e5, "max": 1e5})
    end: tuple[float, float] = field(default=(3000.0, 2500.0), metadata={"min": -1e5, "max": 1e5})
    radius: float = field(default=150.0, metadata={"min": 1.0, "max": 1e5})


@dataclass(frozen=True)
class Obstacles:
    rocks: tuple[Rock, ...] = ()
    shores: tuple[Shore, ...] = ()
    agent_radius: float = field(default=20.0, metadata={"min": 1.0, "max": 1000.0, "doc": "each agent's collision circle"})
    friction: float = field(default=0.5, metadata={"min": 0.0, "max": 10.0, "doc": "0 slides freely along a rock"})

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
    vehicle: str = field(default="boat", metadata={"choices": VEHICLES})
    substeps: int = field(default=8, metadata={"min": 1, "max": 100})
    boat: BoatPair = BoatPair()
    ideal: IdealPair = IdealPair()
    effects: Effects = Effects()
    obstacles: Obstacles = Obstacles()


@dataclass(frozen=True)
class ModelParams:
    extensions: Extensions = Extensions()
    substeps: int = field(default=8, metadata={"min": 1, "max": 50, "doc": "used only with extensions"})
    residual: Residual = Residual()
