"""Fitting the catalogue's extensions of the kinematic model to logged physics episodes.

Each continuous parameter is fitted by ``scipy.optimize.least_squares`` on the one-step
residuals; the integer actuation delay is searched on a grid. Intervals come from the Jacobian at
the optimum; a parameter whose interval is wider than its allowed range is flagged as not
identifiable from the data.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from ..world import effects as E
from ..world.params import ModelParams
from ..world.residual_terms import LAG, TERM_CLASSES, from_coefficients
from .estimate import residuals
from .gap import gap, transitions
from .observation import ObservedLog
from .replay import EpisodeLog


@dataclass(frozen=True)
class Param:
    name: str
    lo: float
    hi: float
    start: float
    null: float  # the value at which the effect is absent


SPACE: dict[str, tuple[Param, ...]] = {
    "speed_lag": (Param("tracker", 0.0, 20.0, 0.5, 0.0), Param("target", 0.0, 20.0, 0.5, 0.0)),
    "turn_rate_limit": (Param("tracker_deg", 1.0, 180.0, 90.0, 180.0), Param("target_deg", 1.0, 180.0, 90.0, 180.0)),
    "drag": (Param("coefficient", 0.0, 0.9, 0.05, 0.0),),
    "current": (Param("vx", -500.0, 500.0, 0.0, 0.0), Param("vy", -500.0, 500.0, 0.0, 0.0)),
    "actuation_delay": (Param("steps", 0, 8, 0, 0),),
    "lateral_slip": (Param("slip", 0.0, 0.99, 0.3, 0.0),),
    "sensor_bias": (Param("range", -1500.0, 1500.0, 0.0, 0.0),),
    "acceleration_limit": tuple(
        Param(f"{a}{p}", 1.0, hi, start, hi)
        for a in ("tracker", "target")
        for p, hi, start in (("", 1e4, 800.0), ("_power", 1e7, 4e5), ("_brake", 1e4, 800.0))
    ),
    "turn_acceleration": (Param("tracker_deg", 1.0, 1e3, 300.0, 1e3), Param("target_deg", 1.0, 1e3, 300.0, 1e3)),
    "speed_turn_limit": (Param("tracker_deg", 0.1, 200.0, 30.0, 200.0), Param("target_deg", 0.1, 200.0, 30.0, 200.0)),
    "lag_by_speed": (Param("tracker", -5.0, 20.0, 0.0, 0.0), Param("target", -5.0, 20.0, 0.0, 0.0)),
}
CANDIDATES = E.CANDIDATES
assert tuple(SPACE) == CANDIDATES, "a fit's space for every catalogue effect, in its order"


def bounded_nulls(name: str) -> int:
    """How many of the effect's parameters are absent at a bound of their range (drag 0, slip 0, a
    turn limit of 180): their likelihood ratio is a mixture of chi-squares, not one chi-square."""
    return sum(p.null in (p.lo, p.hi) for p in SPACE[name])


def effect_params(model: ModelParams, name: str) -> np.ndarray | None:
    """The current values of an extension in ``model`` as a vector (None if absent)."""
    e = getattr(model.extensions, name)
    if e is None:
        return None
    if name == "current":
        return np.array(e.velocity, float)
    return np.array([float(getattr(e, p.name)) for p in SPACE[name]])


def with_effects(base: ModelParams, values: dict[str, np.ndarray]) -> ModelParams:
    kw = {}
    for name, v in values.items():
        if name == "current":
            kw[name] = E.Current((float(v[0]), float(v[1])))
        elif name == "actuation_delay":
            kw[name] = E.ActuationDelay(int(round(v[0])))
        else:
            kw[name] = E.CATALOGUE[name](*[float(x) for x in v])
    return dataclasses.replace(base, extensions=dataclasses.replace(base.extensions, **kw))


def without(base: ModelParams, names: list[str]) -> ModelParams:
    return dataclasses.replace(base, extensions=dataclasses.replace(base.extensions, **{n: None for n in names}))


def model_with(base: ModelParams, values: dict[str, np.ndarray]) -> ModelParams:
    """``base`` with exactly the extensions in ``values`` (any other of its extensions removed)."""
    return with_effects(without(base, list(CANDIDATES)), values)


def effect_summary(model: ModelParams) -> dict:
    return {nm: effect_params(model, nm).round(4).tolist() for nm in CANDIDATES if effect_params(model, nm) is not None}


def _vector(res: np.ndarray) -> np.ndarray:
    """The residuals as least squares takes them: undefined entries 0, and the variables that are undefined
    throughout left out (a deployment's record has no target motion and no speeds; which ones are is the data's,
    not the model's, so the vector keeps its length)."""
    return np.nan_to_num(res[_defined(res)].reshape(-1), nan=0.0)


def _defined(res: np.ndarray) -> np.ndarray:
    return ~np.isnan(res).all(axis=tuple(range(1, res.ndim)))


@dataclass
class Fit:
    values: dict[str, np.ndarray]
    ci: dict[str, np.ndarray] = field(default_factory=dict)
    unidentifiable: list[str] = field(default_factory=list)  # "effect.parameter"


def fit(log: EpisodeLog, base: ModelParams, fixed: dict[str, np.ndarray], names: list[str]) -> Fit:
    """Least-squares fit of the continuous parameters of ``names``, starting from ``fixed`` where
    it has them (a grid for a new delay; a delay in ``fixed`` is searched again among its neighbours)."""
    names = list(names)
    # a deployment's record replays the tracker alone, so the target's parameters do not move its residuals: they are
    # held (at the model's value, else absent) for the target's own fit from its track (monitor.target_fit)
    observed = isinstance(log, ObservedLog)
    delays: list[int | None] = [None]
    screen: dict[int, float] = {}
    if "actuation_delay" in names:
        names.remove("actuation_delay")
        screen = _screen_delays(log, base, fixed, names)
        delays = sorted(screen, key=lambda d: (screen[d], d))[:2]
    best: Fit | None = None
    best_cost = np.inf
    refit: dict[int, float] = {}  # the fitted delays' costs, the other effects refitted with each
    best_steps = 0  # the best fit's transitions (the delay interval's tolerance)
    for d in delays:
        result, cost, res = _fit_at(log, base, fixed, names, observed, d)
        if d is not None:
            refit[d] = cost
        if cost < best_cost:
            best_cost, best, best_steps = cost, result, transitions(res)
    assert best is not None
    if screen:  # the delays the data cannot rule out: a cost no worse than a chi-square(1) step
        _delay_interval(best, best_cost, best_steps, screen, refit, fixed.get("actuation_delay"))
    return best


def _screen_delays(log: EpisodeLog, base: ModelParams, fixed: dict[str, np.ndarray], names: list[str]) -> dict[int, float]:
    """The gap at each delay of the grid (a new delay) or of the fitted one's neighbours, the other effects held."""
    # a new delay: screen the whole grid at the starting values; one already fitted: its neighbours at the values
    # fitted with it (an effect chosen after it may have stood in for a step of it). Then fit the two best.
    # a delay of a whole episode or more: no command lands within one, so all such delays are alike (the top)
    top = min(int(SPACE["actuation_delay"][0].hi), log.steps)
    known = fixed.get("actuation_delay")
    k = None if known is None else min(int(round(float(known[0]))), top)  # one the episodes cannot show: the top
    grid = range(top + 1) if k is None else range(max(k - 1, 0), min(k + 1, top) + 1)
    start = {**{nm: np.array([p.start for p in SPACE[nm]]) for nm in names}, **fixed}
    return {d: gap(residuals(log, with_effects(base, {**start, "actuation_delay": np.array([float(d)])}))) for d in grid}


def _fit_at(log: EpisodeLog, base: ModelParams, fixed: dict[str, np.ndarray], names: list[str], observed: bool,
            d: int | None) -> tuple[Fit, float, np.ndarray]:  # fmt: skip
    """The fit of ``names`` with the delay held at ``d`` (None: no delay of its own): the fit, its gap, its residuals."""
    extra = {} if d is None else {"actuation_delay": np.array([float(d)])}
    scales = _screen_bounds(log, base, fixed, names, extra)
    start, lo, hi, held = _starts(base, fixed, names, observed, scales)

    def unpack(x: np.ndarray, extra: dict = extra) -> dict[str, np.ndarray]:
        out, i = dict(fixed), 0
        out.update(extra)
        for nm in names:
            k = len(SPACE[nm])
            out[nm] = x[i : i + k]
            i += k
        return out

    if not names:
        values = unpack(np.zeros(0))
        res = residuals(log, with_effects(base, values))
        cost = gap(res)
        return Fit(values), cost, res
    x0 = np.clip(np.array(start, float), lo, hi)
    free = ~np.array(held, bool)

    def run(xf: np.ndarray, x0: np.ndarray = x0, free: np.ndarray = free, unpack=unpack) -> np.ndarray:
        return _vector(residuals(log, with_effects(base, unpack(_put(x0, free, xf)))))

    r = optimize.least_squares(run, x0[free], bounds=(np.array(lo)[free], np.array(hi)[free]), diff_step=1e-3,
                               x_scale="jac", max_nfev=60 + 15 * int(free.sum()))  # fmt: skip
    jac = np.zeros((len(r.fun), len(x0)))  # a held parameter: no column, so an unbounded interval
    jac[:, free] = r.jac
    r = optimize.OptimizeResult(x=_put(x0, free, r.x), jac=jac, fun=r.fun)
    values = unpack(r.x)
    res = residuals(log, with_effects(base, values))
    cost = gap(res)
    ci = _intervals(r, names, int(_defined(res).sum()), np.isfinite(res[_defined(res)]).reshape(-1),
                    log.n if isinstance(log, ObservedLog) else None)  # fmt: skip
    return Fit(values, ci, _unidentifiable(ci)), cost, res


def _starts(base: ModelParams, fixed: dict[str, np.ndarray], names: list[str], observed: bool,
            scales: dict[str, float]) -> tuple[list[float], list[float], list[float], list[bool]]:  # fmt: skip
    """Each parameter's start, bounds, and whether it is held (a target's, which a deployment's record cannot move)."""
    start, lo, hi, held = [], [], [], []
    for nm in names:
        cur, given = fixed.get(nm), effect_params(base, nm)  # a held parameter: the model's value where it has one
        for j, p in enumerate(SPACE[nm]):
            unseen = observed and p.name.startswith("target")
            held_at = given[j] if given is not None else p.null
            start.append(cur[j] if cur is not None else held_at if unseen else p.start * scales.get(nm, 1.0))
            lo.append(p.lo)
            hi.append(p.hi)
            held.append(unseen)
    return start, lo, hi, held


def _delay_interval(best: Fit, best_cost: float, best_steps: int, screen: dict[int, float], refit: dict[int, float],
                    known: np.ndarray | None) -> None:  # fmt: skip
    """The delays the data cannot rule out, as ``best``'s interval of the delay: a cost no worse than a chi-square(1) step."""
    d = int(round(best.values["actuation_delay"][0]))
    tol = 3.84 * best_cost / max(best_steps, 1)
    # a new delay: the whole grid's screen; one searched again: its refitted neighbours only (the screen there is
    # at the values fitted with the old delay, which favours it), so the interval is at most a step either side
    ok = [k for k, c in screen.items() if c <= screen[d] + tol] if known is None else \
        [k for k, c in refit.items() if c <= best_cost + tol]  # fmt: skip
    best.ci["actuation_delay"] = np.array([[float(min(*ok, d)), float(max(*ok, d))]])


def _put(x0: np.ndarray, free: np.ndarray, xf: np.ndarray) -> np.ndarray:
    x = x0.copy()
    x[free] = xf
    return x


SCREEN = 2.0 ** np.arange(-4, 4)  # multiples of an actuator bound's start, screened before the fit


def _screen_bounds(log: EpisodeLog, base: ModelParams, fixed: dict[str, np.ndarray], names: list[str],
                   extra: dict[str, np.ndarray]) -> dict[str, float]:  # fmt: skip
    """For each new effect made of bounds only (absent at the top of each range: an acceleration, a turn
    acceleration, a turn per speed), the multiple of its starting values that fits best, the others at their
    starts. A bound that does not bind has no gradient, so a local fit started there would never move."""
    out = {}
    starts = {nm: np.array([p.start for p in SPACE[nm]], float) for nm in names if nm not in fixed}
    for nm in starts:
        if not all(p.null == p.hi for p in SPACE[nm]):
            continue
        lo, hi = np.array([p.lo for p in SPACE[nm]]), np.array([p.hi for p in SPACE[nm]])
        cost = [gap(residuals(log, with_effects(base, {**starts, **fixed, **extra, nm: np.clip(starts[nm] * m, lo, hi)})))
                for m in SCREEN]  # fmt: skip
        out[nm] = float(SCREEN[int(np.argmin(cost))])
    return out


def _intervals(r: optimize.OptimizeResult, names: list[str], blocks: int = 1,
               mask: np.ndarray | None = None, episodes: int | None = None) -> dict[str, np.ndarray]:  # fmt: skip
    """95% intervals from the Jacobian at the optimum. The residual vector is ``blocks`` equal blocks
    (one per variable) with a noise level of their own: a motion residual a right model leaves at
    rounding, a range reading its sensor noise. Each block is weighted by its own variance, taken
    over the entries ``mask`` marks as defined (an out-of-range reading is a 0 in the vector, not data).

    With ``episodes`` (a deployment's record, laid out (blocks, T, episodes)), the covariance is the sandwich
    clustered by episode: there the residuals of one episode are not independent (each measured pose enters two
    of them, and the model carries its own velocity from step to step)."""
    j, f = np.asarray(r.jac, float), np.asarray(r.fun, float)
    mask = np.ones(len(f), bool) if mask is None or len(mask) != len(f) else np.asarray(mask, bool)
    dof = max(int(mask.sum()) - len(r.x), 1)
    if blocks > 1 and len(f) % blocks == 0:
        size = len(f) // blocks
        var = np.array([max(float(np.mean(b[m] ** 2)) if m.any() else 0.0, 1e-18)
                        for b, m in zip(f.reshape(blocks, size), mask.reshape(blocks, size), strict=True)])  # fmt: skip
        w = np.repeat(1.0 / np.sqrt(var), size)
        # each block carries its own variance, so the scale is 1 (with the small-sample factor), counted over
        # the blocks that have noise: a block at rounding (floored) would otherwise shrink every interval
        noisy = int(sum(m.sum() for v, m in zip(var, mask.reshape(blocks, size), strict=True) if v > 1e-18))
        j, s2 = j * w[:, None], noisy / max(noisy - len(r.x), 1) if noisy else float(np.sum((f * w) ** 2)) / dof
    else:
        s2 = float(f @ f) / dof
    # Scale the columns first: an exactly determined parameter (a motion block at rounding) must not
    # push a noisy one (the range bias) below the pseudo-inverse's cut-off and give it a zero width.
    jtj = j.T @ j
    scale = np.sqrt(np.clip(np.diag(jtj), 0.0, None))
    sd = np.full(len(r.x), np.inf)
    live = np.isfinite(scale) & (scale > 0)  # a parameter the residuals do not depend on stays unbounded
    if live.any():
        try:
            corr = jtj[np.ix_(live, live)] / np.outer(scale[live], scale[live])
            cov = np.linalg.pinv(corr) / np.outer(scale[live], scale[live]) * s2
            if episodes:
                cov = _clustered(cov / s2, j[:, live], f * (w if blocks > 1 and len(f) % blocks == 0 else 1.0), episodes)
            sd[live] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        except np.linalg.LinAlgError:
            pass
    sd[~np.isfinite(sd)] = np.inf
    out, i = {}, 0
    for nm in names:
        k = len(SPACE[nm])
        out[nm] = np.stack([r.x[i : i + k] - 1.96 * sd[i : i + k], r.x[i : i + k] + 1.96 * sd[i : i + k]], axis=1)
        i += k
    return out


def _clustered(bread: np.ndarray, j: np.ndarray, f: np.ndarray, episodes: int) -> np.ndarray:
    """The sandwich bread x meat x bread, the meat summed over episodes (entry i belongs to episode i mod
    ``episodes``), with the small-sample factor G / (G - 1)."""
    score = (j * f[:, None]).reshape(-1, episodes, j.shape[1]).sum(axis=0)  # (episodes, parameters)
    meat = score.T @ score * episodes / max(episodes - 1, 1)
    return bread @ meat @ bread


def _unidentifiable(ci: dict[str, np.ndarray]) -> list[str]:
    """Parameters whose interval is unbounded or wider than everything they may take."""
    out = []
    for nm, iv in ci.items():
        for p, (lo, hi) in zip(SPACE[nm], iv, strict=True):
            if not np.isfinite(hi - lo) or hi - lo > p.hi - p.lo:
                out.append(f"{nm}.{p.name}")
    return out


def fit_residual(log: EpisodeLog, model: ModelParams, found: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """The coefficients of discovered terms refitted through the model's own step (``world.residual``), from the
    discovery's as a start. The discovery regresses what the model misses on its terms; put into the model, a
    constant world-frame term is a drift of the body (as a current is) and every correction carries into the
    next step's state, so the coefficients that close the one-step gap in the model are not quite the
    regression's."""
    held = {v: c for v, c in found.items() if v.endswith("." + LAG)}  # how far back terms read: not refitted
    keys = [(v, t) for v, coef in found.items() if v not in held for t in coef]
    if not keys:
        return {}
    reading = {"min": -1500.0, "max": 1500.0}  # Residual.range_reading's range
    meta = {(v, t): reading if v.endswith("range_reading")
            else next(f.metadata for f in dataclasses.fields(TERM_CLASSES[v.split(".")[1]]) if f.name == t)
            for v, t in keys}  # fmt: skip
    lo = np.array([meta[k]["min"] for k in keys])
    hi = np.array([meta[k]["max"] for k in keys])

    def unpack(x: np.ndarray) -> dict[str, dict[str, float]]:
        out: dict[str, dict[str, float]] = dict(held)
        for (v, t), c in zip(keys, x, strict=True):
            out.setdefault(v, {})[t] = float(c)
        return out

    def run(x: np.ndarray) -> np.ndarray:
        return _vector(residuals(log, dataclasses.replace(model, residual=from_coefficients(unpack(x)))))

    x0 = np.clip(np.array([found[v][t] for v, t in keys], float), lo, hi)
    r = optimize.least_squares(run, x0, bounds=(lo, hi), diff_step=1e-3, x_scale="jac", max_nfev=40 + 10 * len(x0))
    return unpack(r.x)
