"""A distribution of kinematic models around one: what robust learning plays its episodes on.

A fitted model is wrong in ways its intervals do not show (a kinematic bound is not a thrust limit), and a
learner that plays one model learns to exploit exactly where it is wrong. Played over models whose dynamics
differ by a relative ``spread``, a strategy scores well only if it does not lean on one setting. The
members are drawn from the model itself (a hash of its parameters seeds the draw): the same model gives the
same members, and a learner's own random stream is untouched, so a resumed run is identical.

>>> from anytime_learning.world.effects import Extensions, SpeedLag
>>> m = ModelParams(Extensions(speed_lag=SpeedLag(0.5, 0.3)))
>>> ms = members(m, 3, 0.2)
>>> ms[0] == m, len(ms), ms[1] == members(m, 3, 0.2)[1]
(True, 3, True)
>>> 0.0 < ms[1].extensions.speed_lag.tracker != 0.5
True
"""

from __future__ import annotations

import dataclasses
import json
import zlib
from dataclasses import fields

import numpy as np

from .effects import ACTUATOR
from .model import ModelParams
from .residual import VARIABLES, Residual

PERTURBED = ("speed_lag", "turn_rate_limit", "drag", "lateral_slip", *ACTUATOR)  # the dynamics; not a current,
# a delay or a sensor's bias, which a fit pins down (they are the same in every member)


def perturb(params: ModelParams, spread: float, rng: np.random.Generator) -> ModelParams:
    """``params`` with each dynamic parameter of its extensions, and each term of its residual, scaled by
    exp(spread z), z standard normal, within the parameter's range. What is absent stays absent: a zero stays
    zero, and a bound at the top of its range (no bound) stays there."""
    ext, kw = params.extensions, {}
    for name in PERTURBED:
        e = getattr(ext, name)
        if e is None:
            continue
        new = {}
        for f in fields(e):
            v, lo, hi = float(getattr(e, f.name)), f.metadata["min"], f.metadata["max"]
            z = rng.standard_normal()  # drawn for every parameter of a present effect, absent or at the top or not
            if v != 0.0 and v < hi:  # below the top, which is "no bound" for a bound: a member keeps its effect
                new[f.name] = float(np.clip(v * np.exp(spread * z), lo, np.nextafter(hi, lo)))
        kw[name] = dataclasses.replace(e, **new)
    return dataclasses.replace(
        params, extensions=dataclasses.replace(ext, **kw), residual=_perturb_residual(params.residual, spread, rng)
    )


def _perturb_residual(res: Residual, spread: float, rng: np.random.Generator) -> Residual:
    """The residual's terms scaled as the dynamics are; its constants (a drift, the reading's offset) stay."""
    agents = {}
    for who in ("tracker", "target"):
        agent, kw = getattr(res, who), {}
        for kind in VARIABLES:
            terms = getattr(agent, kind)
            if terms is None:
                continue
            new = {}
            for f in fields(terms):
                v, z = float(getattr(terms, f.name)), rng.standard_normal()
                if f.name != "const" and v != 0.0:
                    new[f.name] = float(np.clip(v * np.exp(spread * z), f.metadata["min"], f.metadata["max"]))
            kw[kind] = dataclasses.replace(terms, **new)
        agents[who] = dataclasses.replace(agent, **kw)
    return dataclasses.replace(res, **agents)


def members(params: ModelParams, k: int, spread: float) -> tuple[ModelParams, ...]:
    """``params`` itself, then ``k - 1`` perturbations of it (:func:`perturb`), drawn from a generator seeded by
    the model's parameters."""
    if k < 1:
        raise ValueError(f"an ensemble has at least 1 model, not {k}")
    key = json.dumps([dataclasses.asdict(params), spread], sort_keys=True, default=float)  # floats, whatever their type
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    return (params, *(perturb(params, spread, rng) for _ in range(k - 1)))
