"""A residual extension of the kinematic model: a few terms per variable that correct each step.

What the diagnosis discovers beyond the catalogue (``monitor.discovery``) is a formula, per agent and
variable, of what the model misses in one step; ``world.model.residual`` adds it back at every step. The
terms are the discovery's library, defined once here: :func:`features_one` computes them for the model's
step and for the diagnosis's regression alike. Each variable lives in its own frame: position corrections
in the world frame (a current is a constant there), heading corrections in distance units (the heading's
change times the speed), speed corrections in speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .task import jit, wrap

MAX_TERMS = 3  # per variable: a formula a person can read and check against a mechanism
_C = {"min": -1000.0, "max": 1000.0, "doc": "a constant, distance per step"}
_GAIN = {"min": -2.0, "max": 2.0}
_SPEED2 = {"min": -0.01, "max": 0.01}
_TURN = {"min": -10.0, "max": 10.0}


@dataclass(frozen=True)
class PositionTerms:
    """What one step moves the body (x or y, world frame) beyond the model: ``vel`` the axis's ground velocity
    (drag), ``vel_v`` that times the speed, ``lat`` the sideways velocity's share of the axis (slip), ``cmd`` and
    ``cmd_prev`` the commanded velocity on the axis now and a step before (a delay)."""

    const: float = field(default=0.0, metadata=_C)
    vel: float = field(default=0.0, metadata=_GAIN)
    vel_v: float = field(default=0.0, metadata=_SPEED2)
    lat: float = field(default=0.0, metadata=_GAIN)
    cmd: float = field(default=0.0, metadata=_GAIN)
    cmd_prev: float = field(default=0.0, metadata=_GAIN)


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
WIDTH = 6  # columns per variable in the weight and feature rows (the widest library)


@dataclass(frozen=True)
class AgentResidual:
    dx: PositionTerms | None = None
    dy: PositionTerms | None = None
    heading: HeadingTerms | None = None
    speed: SpeedTerms | None = None

    def __post_init__(self) -> None:
        for kind in VARIABLES:
            terms = getattr(self, kind)
            if terms is not None and (n := sum(getattr(terms, t) != 0.0 for t in LIBRARY[kind])) > MAX_TERMS:
                raise ValueError(f"{kind}: {n} terms; at most {MAX_TERMS} per variable")


@dataclass(frozen=True)
class Residual:
    """``world.model.residual``: per agent and variable, the terms added at every step (none by default)."""

    tracker: AgentResidual = AgentResidual()
    target: AgentResidual = AgentResidual()
    range_reading: float = field(default=0.0, metadata={"min": -1500.0, "max": 1500.0, "doc": "on the tracker's reading"})

    @property
    def any(self) -> bool:
        return bool(self.weights().any())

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
    """A residual from discovered formulas: ``{"tracker.dx": {"const": -11.2, "lat": 0.45}, ...}``."""
    agents: dict[str, dict] = {"tracker": {}, "target": {}}
    for variable, coef in found.items():
        agent, kind = variable.split(".")
        if kind in TERM_CLASSES and agent in agents:
            agents[agent][kind] = TERM_CLASSES[kind](**coef)
    reading = found.get("tracker.range_reading", {}).get("const", 0.0)
    return Residual(AgentResidual(**agents["tracker"]), AgentResidual(**agents["target"]), float(reading))


@jit
def features_one(vx: float, vy: float, hd: float, cmd_h: float, cmd_s: float, h_prev: float, v_cmd_prev: float,
                 out: np.ndarray) -> None:  # fmt: skip
    """The library's terms for one agent at the start of a step, into ``out`` (4 x WIDTH, variable-major).
    ``h_prev`` and ``v_cmd_prev`` are the heading and speed commanded the step before: ``turn_prev`` is the turn
    that command still asks of the heading now, which is what a delayed command would do."""
    v = np.sqrt(vx * vx + vy * vy)
    c, s = np.cos(hd), np.sin(hd)
    lat = -vx * s + vy * c
    turn = wrap(cmd_h - hd)
    turn_prev = wrap(h_prev - hd)
    hp = h_prev
    cc, cs = np.cos(cmd_h), np.sin(cmd_h)
    out[:] = 0.0
    out[0], out[1], out[2], out[3], out[4], out[5] = 1.0, vx, vx * v, -lat * s, cmd_s * cc, v_cmd_prev * np.cos(hp)
    out[6], out[7], out[8], out[9], out[10], out[11] = 1.0, vy, vy * v, lat * c, cmd_s * cs, v_cmd_prev * np.sin(hp)
    out[12], out[13], out[14], out[15], out[16] = 1.0, v, v * turn, v * turn_prev, v * turn * abs(turn)
    out[18], out[19], out[20], out[21], out[22] = 1.0, v, v * v, cmd_s, v_cmd_prev


@jit
def features_into(vx, vy, hd, cmd_h, cmd_s, h_prev, v_cmd_prev, out):
    """:func:`features_one` over flat arrays: ``out`` is (n, 4 x WIDTH)."""
    for i in range(vx.shape[0]):
        features_one(vx[i], vy[i], hd[i], cmd_h[i], cmd_s[i], h_prev[i], v_cmd_prev[i], out[i])


@jit
def correct_one(w, f, px, py, hd, vx, vy):
    """The step's corrections ``w`` x ``f`` (features from its start) added to the state it ends in: position,
    then speed (along the velocity), then heading (the velocity turns with it). Returns (x, y, heading, vx, vy)."""
    dx, dy, dh, ds = 0.0, 0.0, 0.0, 0.0
    for j in range(WIDTH):
        dx += w[j] * f[j]
        dy += w[WIDTH + j] * f[WIDTH + j]
        dh += w[2 * WIDTH + j] * f[2 * WIDTH + j]
        ds += w[3 * WIDTH + j] * f[3 * WIDTH + j]
    px += dx
    py += dy
    v = np.sqrt(vx * vx + vy * vy)
    if v > 1e-9:
        k = max(v + ds, 0.0) / v
        vx, vy = vx * k, vy * k
    else:
        vx, vy = max(ds, 0.0) * np.cos(hd), max(ds, 0.0) * np.sin(hd)
    v = np.sqrt(vx * vx + vy * vy)
    if v > 1.0:  # the heading's correction is in distance units: a body at rest has none
        a = dh / v
        ca, sa = np.cos(a), np.sin(a)
        hd = wrap(hd + a)
        vx, vy = vx * ca - vy * sa, vx * sa + vy * ca
    return px, py, hd, vx, vy
