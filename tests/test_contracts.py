"""Contract tests generated from the registries: every effect of the catalogue and every operator is
checked here without anyone writing a test for it. Effects: both worlds, determinism, no change to
the inputs, finite outputs, a visible effect. Operators: valid output, no change to the parents,
determinism."""

import copy
import dataclasses
import typing

import numpy as np
import pytest

from anytime_learning.agents.defaults import random_strategy
from anytime_learning.agents.rules import SIZES, Strategy
from anytime_learning.agents.sensors import N_SENSORS, SPEEDS, TURNS_DEG
from anytime_learning.experiments.config.scenario import Scenario
from anytime_learning.learning import operators as op
from anytime_learning.learning.config import LearnerConfig, OperatorConfig
from anytime_learning.world import effects as E
from anytime_learning.world.model import KinematicModel
from anytime_learning.world.params import ModelParams, PhysicsParams, TargetSpeed, TaskParams
from anytime_learning.world.physics import PhysicsWorld
from anytime_learning.world.rollout import rollout
from anytime_learning.world.task import draw_noise
from tests.conftest import Constant


def example(cls: type) -> object:
    """An instance with every field a third of the way into its allowed range (a non-trivial setting)."""
    kw = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        lo, hi = f.metadata.get("min"), f.metadata.get("max")
        tp = hints[f.name]
        if typing.get_origin(tp) is tuple:  # a vector: a drift of 40 per step, diagonal
            kw[f.name] = tuple(40.0 * (-1) ** i for i in range(len(typing.get_args(tp))))
            continue
        lo = 0.0 if lo is None else lo
        hi = lo + 3.0 if hi is None else hi
        v = lo + (hi - lo) / 3.0
        kw[f.name] = max(int(round(v)), 1) if tp is int else float(v)
    return cls(**kw)


PHYSICS_EFFECTS = [f.name for f in dataclasses.fields(E.Effects)]
MODEL_EFFECTS = [f.name for f in dataclasses.fields(E.Extensions)]
TASK = dataclasses.replace(TaskParams(), detection_p0=0.0)  # no flight: the effect alone moves the agents
POLICY = Constant(turn=np.deg2rad(45.0), speed=450.0)


def play(world: object, seed: int = 0) -> tuple[dict, object]:
    noise = draw_noise(np.random.default_rng(seed), 40, TASK.steps)
    before = noise.u.copy()
    out = rollout(world, POLICY, TASK, TargetSpeed(), noise, trace=True)
    np.testing.assert_array_equal(noise.u, before)  # the world did not touch its inputs
    return out.trace.arrays(), out


def make(world: str, effects: dict) -> object:
    if world == "physics":
        return PhysicsWorld(dataclasses.replace(Scenario().world.physics, effects=E.Effects(**effects)))
    return KinematicModel(ModelParams(extensions=E.Extensions(**effects)))


def test_the_catalogue_registry_names_every_extension() -> None:
    assert set(E.CATALOGUE) == set(MODEL_EFFECTS) and set(PHYSICS_EFFECTS) < set(MODEL_EFFECTS)
    assert isinstance(PhysicsParams().effects, E.Effects)


@pytest.mark.parametrize("world,name", [("physics", n) for n in PHYSICS_EFFECTS] + [("model", n) for n in MODEL_EFFECTS])
def test_every_effect_in_both_worlds(world: str, name: str) -> None:
    fx = example(E.CATALOGUE[name])
    if world == "model" and name == "current":  # the model's current is uniform: shear and vortex are physics only
        fx = dataclasses.replace(fx, shear=0.0, vortex_speed=0.0)
    frozen = copy.deepcopy(fx)
    # in the model, on top of the physics world's built-in limits (drag, say, acts against the lag)
    # (an actuator effect bounds what the plain model does at once: on top of a slow lag it would not bind)
    built_in = () if world == "physics" else ("turn_rate_limit",) if name in E.ACTUATOR else ("speed_lag", "turn_rate_limit")
    under = {k: example(E.CATALOGUE[k]) for k in built_in if k != name}
    a, out_a = play(make(world, {**under, name: fx}))
    b, _ = play(make(world, {**under, name: fx}))
    base, _ = play(make(world, under))
    assert fx == frozen
    for k in ("pos", "heading", "speed", "vel"):
        assert np.isfinite(a[k]).all(), k
        np.testing.assert_array_equal(a[k], b[k])  # same seed, same rollout
    assert np.isfinite(out_a.payoff).all() and ((0 <= out_a.payoff) & (out_a.payoff <= 1)).all()
    moved = any(not np.allclose(a[k], base[k], equal_nan=True) for k in ("pos", "heading", "read_range"))
    assert moved, f"{name} changed nothing in the {world} world"


def _valid(st: Strategy) -> None:
    r = len(st)
    assert r >= 1
    for f in ("lo", "hi"):
        arr = getattr(st, f)
        assert arr.shape == (r, N_SENSORS) and ((0 <= arr) & (arr < SIZES)).all(), f
    assert ((0 <= st.turn) & (st.turn < len(TURNS_DEG))).all() and ((0 <= st.speed) & (st.speed < len(SPEEDS))).all()
    for f in ("mean", "var", "default", "age", "activity"):
        assert len(getattr(st, f)) == r, f
    assert np.isfinite(st.mean).all() and (st.var >= 0).all()


def _experience(st: Strategy, rng: np.random.Generator) -> op.Experience:
    e, t = 12, 20
    fired = rng.integers(-1, len(st), (e, t))
    kind = rng.integers(-1, 3, (e, t)).astype(np.int8)
    values = np.stack([rng.integers(0, s, (e, t)) for s in SIZES], axis=-1)
    return op.Experience(rng.choice([0.1, 0.5, 1.0], e), fired, kind, values)


def _snapshot(st: Strategy) -> dict:
    return {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in vars(st).items()}


@pytest.mark.parametrize("name", list(op.OPERATORS))
def test_every_operator(name: str) -> None:
    o = op.OPERATORS[name]
    cfg = LearnerConfig(max_rules=24, operators=OperatorConfig(mutation=0.3, creep=0.3))  # rates that act on small cases
    changed = 0
    for seed in range(8):
        rng = np.random.default_rng(seed)
        parents = tuple(random_strategy(rng, int(rng.integers(2, 40))) for _ in range(o.arity))
        for p in parents:
            p.mean, p.var, p.age = rng.random(len(p)), rng.random(len(p)) * 0.05, rng.integers(0, 10, len(p))
            p.activity = rng.random(len(p))
        exp = _experience(parents[0], rng)
        before = [_snapshot(p) for p in parents]
        out = o.apply(parents, exp, np.random.default_rng(100 + seed), cfg)
        again = o.apply(parents, exp, np.random.default_rng(100 + seed), cfg)
        for p, snap in zip(parents, before, strict=True):
            for k, v in snap.items():
                np.testing.assert_array_equal(getattr(p, k), v, err_msg=f"{name} changed its parent's {k}")
        assert isinstance(out, list) and len(out) == len(again)
        for x, y in zip(out, again, strict=True):
            _valid(x)
            for k in ("lo", "hi", "turn", "speed", "mean"):
                np.testing.assert_array_equal(getattr(x, k), getattr(y, k))  # deterministic given the generator
            assert all(x is not p for p in parents) or name in ("dedupe", "cap", "mutation", "creep")
        p0 = parents[0]
        keys = ("lo", "hi", "turn", "speed")
        differs = [len(x) != len(p0) or any(not np.array_equal(getattr(x, k), getattr(p0, k)) for k in keys) for x in out]
        changed += any(differs)
    if o.kind != "housekeeping":
        assert changed >= 2, f"{name} did nothing in 8 tries"
