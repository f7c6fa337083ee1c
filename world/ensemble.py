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
from typing import Any

import numpy as np

from .effects import ACTUATOR
from .params import ModelParams
from .residual_terms import VARIABLES, Residual

PERTURBED = ("speed_lag", "turn_rate_limit", "drag", "lateral_slip", *ACTUATOR)  # the dynamics; not a current,
# a delay or a sensor's bias, which a fit pins down (they are the same in every member)


def perturb(params: ModelParams, spread: float, rng: np.random.Generator) -> ModelParams:
    """``params`` with each dynamic parameter of its extensions, and each term of its residual, scaled by
    exp(spread z), z standard normal, within the parameter's range. What is absent stays absent: a zero stays
    zero, and a bound at the top of its range (no bound) stays there."""
    ext = params.extensions
    kw = {name: _scaled(getattr(ext, name), spread, rng) for name in PERTURBED if getattr(ext, name) is not None}
    return dataclasses.replace(
        params, extensions=dataclasses.replace(ext, **kw), residual=_perturb_residual(params.residual, spread, rng)
    )


def _scaled(obj: Any, spread: float, rng: np.random.Generator, keep: tuple[str, ...] = ()) -> Any:
    """The parameter dataclass ``obj`` with each field not in ``keep`` scaled by exp(spread z), within its range and
    below its top (for a bound, the top is "no bound": a member keeps its effect); a zero stays zero."""
    new = {}
    for f in fields(obj):
        v, lo, hi = float(getattr(obj, f.name)), f.metadata["min"], f.metadata["max"]
        z = rng.standard_normal()  # drawn for every field, kept or not
        if f.name not in keep and v != 0.0 and v < hi:
            new[f.name] = float(np.clip(v * np.exp(spread * z), lo, np.nextafter(hi, lo)))
    return dataclasses.replace(obj, **new)


def _perturb_residual(res: Residual, spread: float, rng: np.random.Generator) -> Residual:
    """The residual's terms scaled as the dynamics are; its constants (a drift, the reading's offset) stay."""
    agents = {}
    for who in ("tracker", "target"):
        agent = getattr(res, who)
        kw = {kind: _scaled(getattr(agent, kind), spread, rng, keep=("const",)) for kind in VARIABLES
              if getattr(agent, kind) is not None}  # fmt: skip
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
