"""The residual extension's terms (``world.model.residual``): which terms a variable may have, and their
coefficients, apart from the kernels that apply them (``world.residual``). Light: no numba."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .fields import bounded

MAX_TERMS = 3  # per variable: a formula a person can read and check against a mechanism
MAX_LAG = 10  # steps back the ``*_prev`` terms may read: as long as the catalogue's actuation delay
_C = {"min": -1000.0, "max": 1000.0, "doc": "a constant, distance per step"}
_GAIN = {"min": -2.0, "max": 2.0}
_SPEED2 = {"min": -0.01, "max": 0.01}
_TURN = {"min": -10.0, "max": 10.0}


@dataclass(frozen=True)
class PositionTerms:
    """What one step moves the body (x or y, world frame) beyond the model: ``vel`` the axis's ground velocity
    (drag), ``vel_v`` that times the speed, ``lat`` the sideways velocity's share of the axis and ``swing`` the
    speed times the step's turn across the heading (slip: sideways velocity kept, and made by a turn the velocity
    lags), ``cmd`` and ``cmd_prev`` the commanded velocity on the axis now and ``lag`` steps before (a delay)."""

    const: float = field(default=0.0, metadata=_C)
    vel: float = field(default=0.0, metadata=_GAIN)
    vel_v: float = field(default=0.0, metadata=_SPEED2)
    lat: float = field(default=0.0, metadata=_GAIN)
    cmd: float = field(default=0.0, metadata=_GAIN)
    cmd_prev: float = field(default=0.0, metadata=_GAIN)
    swing: float = field(default=0.0, metadata=_GAIN)


@dataclass(frozen=True)
class HeadingTerms:
    """The heading's change beyond the model, in distance units (times the speed): the commanded turn now
    (``v_turn``) and a step before (``v_turn_prev``), and a turn that grows with its own size."""

    const: float = field(default=0.0, metadata=_C)
    v: float = field(default=0.0, metadata=_GAIN)
    v_turn: float = field(default=0.0, metadata=_TURN)
    v_turn_prev: float = field(default=0.0, metadata=_TURN)
    v_turn_abs_turn: float = field(default=0.0, metadata=_TURN)


@dataclass(frozen=True)
class SpeedTerms:
    """The speed's change beyond the model: in proportion to it (drag), to its square, to the commanded speed
    now and a step before."""

    const: float = field(default=0.0, metadata=_C)
    v: float = field(default=0.0, metadata=_GAIN)
    v_v: float = field(default=0.0, metadata=_SPEED2)
    v_cmd: float = field(default=0.0, metadata=_GAIN)
    v_cmd_prev: float = field(default=0.0, metadata=_GAIN)


VARIABLES = ("dx", "dy", "heading", "speed")
TERM_CLASSES = {"dx": PositionTerms, "dy": PositionTerms, "heading": HeadingTerms, "speed": SpeedTerms}
LIBRARY = {kind: tuple(f.name for f in fields(cls)) for kind, cls in TERM_CLASSES.items()}
LAG = "lag"  # the key of an agent's lag among discovered formulas: ``{"tracker.lag": {"steps": 3}}``
WIDTH = 7  # columns per variable in the weight and feature rows (the widest library)


@dataclass(frozen=True)
class AgentResidual:
    """One agent's terms. ``lag`` is how many steps back the ``*_prev`` terms read the command: 1 the step
    before; a command that acts ``k`` steps late shows as the command ``k`` steps before, less the one now."""

    dx: PositionTerms | None = None
    dy: PositionTerms | None = None
    heading: HeadingTerms | None = None
    speed: SpeedTerms | None = None
    lag: int = bounded(1, 1, MAX_LAG, doc="steps back the *_prev terms read the command")

    def __post_init__(self) -> None:
        if not (isinstance(self.lag, int) and 1 <= self.lag <= MAX_LAG):  # the model's kernels index their history by it
            raise ValueError(f"lag: {self.lag!r}; allowed: an integer in [1, {MAX_LAG}]")
        for kind in VARIABLES:
            terms = getattr(self, kind)
            if terms is not None and (n := sum(getattr(terms, t) != 0.0 for t in LIBRARY[kind])) > MAX_TERMS:
                raise ValueError(f"{kind}: {n} terms; at most {MAX_TERMS} per variable")


@dataclass(frozen=True)
class Residual:
    """``world.model.residual``: per agent and variable, the terms added at every step (none by default)."""

    tracker: AgentResidual = AgentResidual()
    target: AgentResidual = AgentResidual()
    range_reading: float = bounded(0.0, -1500.0, 1500.0, doc="on the tracker's reading")

    @property
    def any(self) -> bool:
        return bool(self.weights().any())

    def lags(self) -> tuple[int, int]:
        """Each agent's :attr:`AgentResidual.lag`: how far back its ``*_prev`` terms read."""
        return self.tracker.lag, self.target.lag

    def drift(self) -> np.ndarray:
        """(2, 2) each agent's constant world-frame position terms (dx, dy): a drift, which the model adds to the
        body's ground velocity as it adds a current."""
        w = self.weights()
        return np.stack([w[:, 0], w[:, WIDTH]], axis=-1)

    def weights(self) -> np.ndarray:
        """(2, 4 x WIDTH) per agent, variable-major: the coefficients :func:`features_one` is weighed by."""
        out = np.zeros((2, len(VARIABLES) * WIDTH))
        for a, agent in enumerate((self.tracker, self.target)):
            for k, kind in enumerate(VARIABLES):
                terms = getattr(agent, kind)
                if terms is not None:
                    for j, t in enumerate(LIBRARY[kind]):
                        out[a, k * WIDTH + j] = getattr(terms, t)
        return out


def from_coefficients(found: dict[str, dict[str, float]]) -> Residual:
    """A residual from discovered formulas: ``{"tracker.dx": {"const": -11.2, "lat": 0.45}, ...}``, with
    ``{"tracker.lag": {"steps": 3}}`` where an agent's ``*_prev`` terms read further back than the step before."""
    agents: dict[str, dict] = {"tracker": {}, "target": {}}
    for variable, coef in found.items():
        agent, kind = variable.split(".")
        if kind in TERM_CLASSES and agent in agents:
            agents[agent][kind] = TERM_CLASSES[kind](**coef)
        elif kind == LAG and agent in agents:
            agents[agent]["lag"] = int(coef["steps"])
    reading = found.get("tracker.range_reading", {}).get("const", 0.0)
    return Residual(AgentResidual(**agents["tracker"]), AgentResidual(**agents["target"]), float(reading))
