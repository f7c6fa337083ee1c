"""Rules and strategies as data, and their human-readable YAML form.

A rule is IF c1 AND ... AND c6 THEN SET turn AND speed. Each condition is an interval
``[lo, hi]`` over one coarse sensor, in the sensor's own steps; on a cyclic sensor ``lo > hi``
wraps (bearing [315, 45] = ahead +-45). A condition spanning the whole scale is "any".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import yaml

from ..world.errors import InputError
from ..world.task import jit
from .sensors import N_SENSORS, SENSOR_INDEX, SENSORS, SPEEDS, TURNS_DEG

MAX_RULES = 64
SIZES = np.array([s.size for s in SENSORS])


class StrategyError(InputError):
    """A malformed strategy file; the message names the file, the key and what is allowed."""


# Where each per-rule field lives: integer fields in one (R, 15) array, payoff statistics in one
# (R, 3) array, the default flag alone, so taking, copying and joining rules (the GA's hot path) indexes
# three arrays.
LO, HI, TURN, SPEED, AGE = 0, N_SENSORS, 2 * N_SENSORS, 2 * N_SENSORS + 1, 2 * N_SENSORS + 2  # columns of the ints
MEAN, VAR, ACTIVITY = 0, 1, 2  # columns of the floats
_INTS = {"lo": slice(LO, LO + N_SENSORS), "hi": slice(HI, HI + N_SENSORS), "turn": TURN, "speed": SPEED, "age": AGE}
_FLOATS = {"mean": MEAN, "var": VAR, "activity": ACTIVITY}


@jit
def strength_of(mean: np.ndarray, var: np.ndarray, sd_weight: float) -> np.ndarray:
    """Strength = mean - b * sd of each rule's payoffs (the one copy of it, for Python and kernels alike)."""
    out = np.empty(mean.shape[0])
    for j in range(mean.shape[0]):
        out[j] = mean[j] - sd_weight * np.sqrt(np.maximum(var[j], 0.0))
    return out


def _column(store: str, at: int | slice | None = None) -> property:
    """A field as a view of its storage (``at`` None: the whole one-column store)."""
    where = slice(None) if at is None else (slice(None), at)

    def get(self: Strategy) -> np.ndarray:
        return getattr(self, store)[where]

    def put(self: Strategy, value: object) -> None:
        if np.ndim(value) and np.shape(value)[0] != len(self):
            raise ValueError(f"{len(self)} rules, {np.shape(value)[0]} values")
        getattr(self, store)[where] = value

    return property(get, put)


class Strategy:
    """A set of rules as parallel arrays; the learner's unit of selection.

    ``mean`` and ``var`` are each rule's payoff statistics (profit sharing); ``age`` counts the
    generations a rule has lived and ``activity`` is a running average of how often it fires.
    Each field reads as an array of the rules (``lo`` and ``hi`` are (R, 6)); writing into it, or
    assigning an array of the same length, changes the strategy.
    """

    lo = _column("_ints", _INTS["lo"])
    hi = _column("_ints", _INTS["hi"])
    turn = _column("_ints", _INTS["turn"])  # index into TURNS_DEG
    speed = _column("_ints", _INTS["speed"])  # index into SPEEDS
    age = _column("_ints", _INTS["age"])
    mean = _column("_floats", _FLOATS["mean"])
    var = _column("_floats", _FLOATS["var"])
    activity = _column("_floats", _FLOATS["activity"])
    default = _column("_default")

    def __init__(self, lo: object, hi: object, turn: object, speed: object, mean: object = None, var: object = None,
                 default: object = None, age: object = None, name: str = "", activity: object = None) -> None:  # fmt: skip
        turn = np.asarray(turn, np.int64).reshape(-1)
        r = len(turn)
        ints = np.empty((r, AGE + 1), np.int64)
        ints[:, _INTS["lo"]] = np.asarray(lo, np.int64).reshape(r, N_SENSORS)
        ints[:, _INTS["hi"]] = np.asarray(hi, np.int64).reshape(r, N_SENSORS)
        ints[:, TURN] = turn
        ints[:, SPEED] = np.asarray(speed, np.int64).reshape(r)
        ints[:, AGE] = 0 if age is None else np.asarray(age, np.int64).reshape(r)
        floats = np.empty((r, ACTIVITY + 1))
        floats[:, MEAN] = 0.5 if mean is None else np.asarray(mean, np.float64).reshape(r)
        floats[:, VAR] = 0.0 if var is None else np.asarray(var, np.float64).reshape(r)
        floats[:, ACTIVITY] = 1.0 if activity is None else np.asarray(activity, np.float64).reshape(r)
        flags = np.zeros(r, bool) if default is None else np.array(default, np.bool_).reshape(r)
        self._ints, self._floats, self._default, self.name = ints, floats, flags, name

    def __len__(self) -> int:
        return self._ints.shape[0]

    def __repr__(self) -> str:
        return f"Strategy({self.name!r}, {len(self)} rules)"

    def strength(self, sd_weight: float = 0.1) -> np.ndarray:
        """Strength = mean - b * sd of the rule's payoffs."""
        return strength_of(self.mean, self.var, float(sd_weight))

    def take(self, idx: np.ndarray) -> Strategy:
        """A new strategy made of the rules at ``idx`` (copies)."""
        return Strategy.from_arrays(self._ints[idx], self._floats[idx], self._default[idx], self.name)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The storage itself, for compiled operators: ints (R, 15) with columns LO.., HI.., TURN, SPEED,
        AGE; floats (R, 3) with MEAN, VAR, ACTIVITY; the default flags (R,)."""
        return self._ints, self._floats, self._default

    @classmethod
    def from_arrays(cls, ints: np.ndarray, floats: np.ndarray, default: np.ndarray, name: str = "") -> Strategy:
        """The inverse of :meth:`arrays`: the arrays are used as they are, not copied or checked (the GA's
        hot path)."""
        st = object.__new__(cls)
        st._ints, st._floats, st._default, st.name = ints, floats, default, name
        return st

    def copy(self) -> Strategy:
        return Strategy.from_arrays(self._ints.copy(), self._floats.copy(), self._default.copy(), self.name)

    def scatter_stats(self, parts: list[Strategy]) -> None:
        """Hand this strategy's payoff statistics back to the ``parts`` it was concatenated from, in place."""
        o = 0
        for p in parts:
            p._floats[:] = self._floats[o : o + len(p)]
            o += len(p)

    @staticmethod
    def concat(parts: list[Strategy], name: str = "") -> Strategy:
        """The rules of ``parts`` in order, copied (none: a strategy without rules)."""
        if not parts:
            return Strategy(np.zeros((0, N_SENSORS)), np.zeros((0, N_SENSORS)), [], [], name=name)
        return Strategy.from_arrays(np.concatenate([p._ints for p in parts]), np.concatenate([p._floats for p in parts]),
                                    np.concatenate([p._default for p in parts]), name)  # fmt: skip

    def contains(self, values: np.ndarray) -> np.ndarray:
        """(R, 6, N) bool: does each rule's condition hold for each of N sensor vectors (6, N)?"""
        v = values[None, :, :]
        lo, hi = self.lo[:, :, None], self.hi[:, :, None]
        return np.where(lo <= hi, (lo <= v) & (v <= hi), (v >= lo) | (v <= hi))


def full_interval(k: int) -> tuple[int, int]:
    return 0, int(SIZES[k]) - 1


def is_any(lo: int, hi: int, k: int) -> bool:
    s = SENSORS[k]
    return (lo, hi) == full_interval(k) or (s.cyclic and (hi + 1) % s.size == lo)


def to_dict(strategy: Strategy) -> dict[str, Any]:
    """The human-readable form: conditions and actions in world units."""
    rules = []
    for j in range(len(strategy)):
        cond = {}
        for k, s in enumerate(SENSORS):
            lo, hi = int(strategy.lo[j, k]), int(strategy.hi[j, k])
            if not is_any(lo, hi, k):
                cond[s.name] = [_num(s.value(lo)), _num(s.value(hi))]
        rule: dict[str, Any] = {
            "if": cond,
            "then": {"turn": _num(TURNS_DEG[strategy.turn[j]]), "speed": _num(SPEEDS[strategy.speed[j]])},
            "strength": float(strategy.mean[j]),
            "sd": math.sqrt(max(float(strategy.var[j]), 0.0)),
        }
        if strategy.default[j]:
            rule["default"] = True
        rules.append(rule)
    return {"name": strategy.name, "rules": rules}


def _num(x: float) -> int | float:
    return int(x) if float(x).is_integer() else float(x)


def from_dict(data: Any, source: str = "<strategy>") -> Strategy:
    """Parse the YAML form, with errors that name the file, the key and what is allowed."""

    def fail(key: str, msg: str) -> StrategyError:
        return StrategyError(f"{source}: {key}: {msg}")

    if not isinstance(data, dict) or not isinstance(data.get("rules"), list):
        raise fail("rules", "expected a mapping with a list 'rules'")
    unknown = [k for k in data if k not in ("name", "rules")]
    if unknown:
        raise fail(str(unknown[0])[:40], "unknown key; allowed: name, rules")
    rules = data["rules"]
    if not 1 <= len(rules) <= MAX_RULES:
        raise fail("rules", f"expected 1 to {MAX_RULES} rules, got {len(rules)}")
    n = len(rules)
    lo = np.zeros((n, N_SENSORS), np.int64)
    hi = np.tile(SIZES - 1, (n, 1))
    turn, speed = np.zeros(n, np.int64), np.zeros(n, np.int64)
    mean, var, default = np.full(n, 0.5), np.zeros(n), np.zeros(n, bool)
    for j, rule in enumerate(rules):
        key = f"rules[{j}]"
        if not isinstance(rule, dict):
            raise fail(key, "expected a mapping with 'if' and 'then'")
        extra = [k for k in rule if k not in ("if", "then", "strength", "sd", "default")]
        if extra:
            raise fail(f"{key}.{str(extra[0])[:40]}", "unknown key; allowed: if, then, strength, sd, default")
        _condition(rule.get("if") or {}, key, lo[j], hi[j], fail)
        turn[j], speed[j] = _action(rule.get("then"), key, fail)
        for k_, lim in (("strength", (-1.0, 2.0)), ("sd", (0.0, 2.0))):
            x = rule.get(k_, mean[j] if k_ == "strength" else 0.0)
            if not is_finite_number(x) or not lim[0] <= x <= lim[1]:
                raise fail(f"{key}.{k_}", f"expected a number in [{lim[0]}, {lim[1]}]")
        mean[j] = rule.get("strength", 0.5)
        var[j] = float(rule.get("sd", 0.0)) ** 2
        d = rule.get("default", False)
        if not isinstance(d, bool):
            raise fail(f"{key}.default", "expected true or false")
        default[j] = d
    name = data.get("name", "")
    if not isinstance(name, (str, int, float)) or isinstance(name, bool) or len(str(name)) > 200:
        raise fail("name", "expected a short string (at most 200 characters)")
    return Strategy(lo, hi, turn, speed, mean, var, default, None, str(name))


def _condition(cond: Any, key: str, lo: np.ndarray, hi: np.ndarray, fail: Any) -> None:
    """A rule's ``if``, checked, into its row of condition bounds ``lo``, ``hi`` (a sensor it leaves out: any value)."""
    if not isinstance(cond, dict):
        raise fail(f"{key}.if", "expected a mapping of sensor: [low, high]")
    for name, iv in cond.items():
        if name not in SENSOR_INDEX:
            raise fail(f"{key}.if.{str(name)[:40]}", f"unknown sensor; allowed: {', '.join(SENSOR_INDEX)}")
        k = SENSOR_INDEX[name]
        if not (isinstance(iv, list) and len(iv) == 2 and all(is_finite_number(x) for x in iv)):
            raise fail(f"{key}.if.{name}", "expected [low, high], two finite numbers in world units")
        if SENSORS[k].cyclic and abs(iv[1] - iv[0]) >= 360:  # the whole circle, e.g. [0, 360]
            continue
        try:
            a, b = SENSORS[k].index(iv[0]), SENSORS[k].index(iv[1])
        except ValueError as e:
            raise fail(f"{key}.if.{name}", str(e)) from None
        if a > b and not SENSORS[k].cyclic:
            raise fail(f"{key}.if.{name}", "low > high is allowed only on cyclic sensors (bearing, heading)")
        lo[k], hi[k] = a, b


def _action(then: Any, key: str, fail: Any) -> tuple[int, int]:
    """A rule's ``then``, checked: the indices of its turn and speed in the action set."""
    if not isinstance(then, dict) or set(then) != {"turn", "speed"}:
        raise fail(f"{key}.then", "expected {turn: deg, speed: units}")
    if not is_finite_number(then["turn"]) or then["turn"] not in TURNS_DEG:
        raise fail(f"{key}.then.turn", f"allowed: {[_num(t) for t in TURNS_DEG]}")
    if not is_finite_number(then["speed"]) or then["speed"] not in SPEEDS:
        raise fail(f"{key}.then.speed", f"allowed: {[_num(s) for s in SPEEDS]}")
    return TURNS_DEG.index(then["turn"]), SPEEDS.index(then["speed"])


def is_whole_number(x: object) -> bool:
    """An int, never a bool (a record's episode number, a block's size)."""
    return isinstance(x, int) and not isinstance(x, bool)


def is_finite_number(x: object) -> bool:
    """A finite int or float; never a bool (YAML's false is not speed 0)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an integer too large for a float
        return False


def dump(strategy: Strategy) -> str:
    return yaml.safe_dump(to_dict(strategy), sort_keys=False, default_flow_style=None)
