"""Beyond the catalogue: what the remaining one-step residual still says about the world.

Per variable, a formula of at most three terms for what the model misses (the negated residual), from a
small library in the frame where each effect lives (``LIBRARY``), chosen by forward selection with BIC
over episodes, refitted by least squares and scored on held-out episodes. A current the catalogue was
not allowed to name comes back as constant world-frame position corrections ``tracker.dx``,
``tracker.dy``; drag as a loss in proportion to the velocity; slip as sideways velocity kept and the sideways
drift of a turn (``swing``); a delay as the command ``lag`` steps before, each agent's lag chosen by BIC; a
sensor bias as a constant on the range reading. The same held-out
scoring is the test of the remaining gap: a residual that no term predicts on held-out episodes is noise
(the model's floor).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..world.effects import delay_steps
from ..world.model import KinematicModel
from ..world.params import ModelParams
from ..world.residual import features_into
from ..world.residual_terms import LIBRARY as RESIDUAL_LIBRARY
from ..world.residual_terms import MAX_LAG, MAX_TERMS, VARIABLES, WIDTH, Residual
from ..world.task import TRACKER, wrap_angle
from .estimate import estimate, observed_residuals, residuals
from .gap import OBS, episode_gaps, gap, paired_p
from .observation import ObservedLog
from .replay import AGENTS, EpisodeLog, applied_commands, one_step, previous_commands
from .verdict import RemainingGap

TRACE = 0.005  # a formula that closes less of the whole held-out gap than this is not reported
# Each variable's library is the residual extension's (``world.residual``), in the frame where the effects it
# would show live; a range reading gets a constant only (a bias), which is a sensor's, not the model's.
LIBRARY = {**RESIDUAL_LIBRARY, "range_reading": ("const",)}
TARGETS = tuple(f"{a}.{v}" for a in AGENTS for v in ("dx", "dy", "heading", "speed")) + ("tracker.range_reading",)


@dataclass(frozen=True)
class Steps:
    """What the library is computed from, per step (T, 2, N, ...), whatever the lag: the states each step starts with,
    the commands the model applies, the turn it makes, and the commands given before (``MAX_LAG`` deep, oldest
    first, as :func:`monitor.replay.previous_commands` keeps them)."""

    vel: np.ndarray
    heading: np.ndarray
    h_cmd: np.ndarray
    s_cmd: np.ndarray
    turned: np.ndarray
    before: np.ndarray


@dataclass(frozen=True)
class Residuals:
    """What the model misses on one set of episodes, per target (T, N), and the library of each kind of target."""

    miss: dict[str, np.ndarray]
    library: dict[str, np.ndarray]
    res: np.ndarray  # the (variables, T, N) residuals, for the gap
    heading: np.ndarray  # (T, 2, N) the heading each step starts with: the frame of the position rows
    steps: Steps  # what the library is computed from (a deployment's record: the model's estimates)


def steps_of(log: EpisodeLog, model: ModelParams) -> Steps:
    """The library's inputs from ``log``'s states, once for every lag: only which earlier command is read depends on it."""
    h_cmd, s_cmd = applied_commands(log, delay_steps(model.extensions), KinematicModel(model).water[TRACKER])
    turned = wrap_angle(one_step(log, dataclasses.replace(model, residual=Residual()))["heading"] - log.heading[:-1])
    before = previous_commands(log, h_cmd, s_cmd, MAX_LAG)
    return Steps(log.vel[:-1], log.heading[:-1], h_cmd, s_cmd, turned, before)


def library(steps: Steps, lags: tuple[int, int] = (1, 1)) -> dict[str, np.ndarray]:
    """Per kind of variable (``LIBRARY``'s keys), its terms' columns (T, 2, N, terms), computed by the very
    function the model's residual step uses (``world.residual.features_one``); each agent's ``*_prev`` terms read
    the command ``lags[agent]`` steps before."""
    shape = steps.h_cmd.shape
    prev = np.stack([steps.before[:, a, :, MAX_LAG - lag] for a, lag in enumerate(lags)], axis=1)  # (T, 2, N, 2)
    flat = lambda a: np.ascontiguousarray(a, dtype=float).reshape(-1)
    f = np.empty((int(np.prod(shape)), 4 * WIDTH))
    features_into(flat(steps.vel[..., 0]), flat(steps.vel[..., 1]), flat(steps.heading), flat(steps.h_cmd),
                  flat(steps.s_cmd), flat(prev[..., 0]), flat(prev[..., 1]), flat(steps.turned), f)  # fmt: skip
    f = f.reshape(*shape, 4 * WIDTH)
    out = {kind: f[..., k * WIDTH : k * WIDTH + len(LIBRARY[kind])] for k, kind in enumerate(VARIABLES)}
    out["range_reading"] = np.ones((*shape, 1))
    return out


def misses(log: EpisodeLog | ObservedLog, model: ModelParams) -> Residuals:
    if isinstance(log, ObservedLog):  # the states are the model's estimates, the truth the measured poses
        e = estimate(log, model)
        res, states = observed_residuals(log, model, e), e.log
        err = np.where(np.isfinite(res[:2]).all(axis=0)[:, None, :, None] & (np.arange(2) == TRACKER)[None, :, None, None],
                       e.pred["pos"] - log.pose[1:, ..., :2], np.nan)  # fmt: skip
    else:
        res, states = residuals(log, model), log
        err = one_step(log, model)["pos"] - log.pos[1:]  # (T, 2, N, 2) world frame
    miss = {}
    for a, ag in enumerate(AGENTS):
        miss[f"{ag}.dx"], miss[f"{ag}.dy"] = -err[:, a, :, 0], -err[:, a, :, 1]
        miss[f"{ag}.heading"], miss[f"{ag}.speed"] = -res[4 * a + 2], -res[4 * a + 3]
    miss["tracker.range_reading"] = -res[OBS]
    steps = steps_of(states, model)
    return Residuals(miss, library(steps), res, states.heading[:-1], steps)


def _corrected(r: Residuals, pred: dict[str, np.ndarray]) -> np.ndarray:
    """The residual array after adding the predicted corrections of some targets."""
    res = r.res.copy()
    hd = r.heading
    c, s = np.cos(hd), np.sin(hd)
    for a, ag in enumerate(AGENTS):
        dx, dy = pred.get(f"{ag}.dx"), pred.get(f"{ag}.dy")
        dx = np.zeros_like(c[:, a]) if dx is None else dx
        dy = np.zeros_like(c[:, a]) if dy is None else dy
        res[4 * a] += dx * c[:, a] + dy * s[:, a]  # along-track (residual = prediction - truth)
        res[4 * a + 1] += -dx * s[:, a] + dy * c[:, a]
        for k, v in ((2, "heading"), (3, "speed")):
            if f"{ag}.{v}" in pred:
                res[4 * a + k] += pred[f"{ag}.{v}"]
    if "tracker.range_reading" in pred:
        res[OBS] += pred["tracker.range_reading"]
    return res


def _support(delta_bic: float, closure: float, own: float, material: float) -> str:
    """Kass and Raftery's bands for a difference in BIC; "strong" also needs a material held-out closure: of the
    variable's own miss (``material``, the diagnosis's min_closure) and of the whole gap (a quarter of that). A
    formula that BIC likes on many steps of a variable the gap hardly has is no finding."""
    if delta_bic > 10 and own >= material and closure >= material / 4:
        return "strong"
    return "weak" if delta_bic > 2 or (delta_bic > 0 and own >= material) else "none"


def _term_name(t: str) -> str:
    return {"const": ""}.get(t, t)


def formula(target: str, coef: dict[str, float], lag: int = 1) -> str:
    """The formula as a person reads it; a term that reads further back than the step before says how far.

    >>> formula("tracker.dx", {"cmd": -0.98, "cmd_prev": 1.01}, lag=3)
    'missing tracker.dx = -0.98·cmd +1.01·cmd_prev(t-3)'
    """
    name = lambda t: _term_name(t) + (f"(t-{lag})" if lag != 1 and t.endswith("_prev") else "")
    parts = [f"{c:+.4g}" + (f"·{name(t)}" if t != "const" else "") for t, c in coef.items()]
    return f"missing {target} = " + (" ".join(parts).lstrip("+") if parts else "0")


def _lags(fit_r: Residuals) -> tuple[int, int]:
    """How far back each agent's ``*_prev`` terms read: the lag whose formulas leave the least of the agent's
    miss on the fitting episodes, where that buys positive evidence in BIC over the step before (one parameter
    more, counted over episodes); a command that acts ``k`` steps late reads as the one ``k`` steps before."""
    n = next(iter(fit_r.miss.values())).shape[1]
    libs = [fit_r.library, *(library(fit_r.steps, (lag, lag)) for lag in range(2, MAX_LAG + 1))]
    left = np.zeros((MAX_LAG, 2))
    for target in TARGETS[:-1]:  # the range reading has a constant only
        agent, kind = AGENTS.index(target.split(".")[0]), target.split(".")[1]
        y = fit_r.miss[target]
        ok = np.isfinite(y)  # the same steps for every lag: a longer one reaches back past where the states begin
        for lib in libs:
            ok &= np.isfinite(lib[kind][:, agent]).all(axis=-1)
        for lag, lib in enumerate(libs, start=1):
            x = lib[kind][:, agent]
            chosen = _select(x[ok], y[ok], n) if ok.sum() >= 2 * x.shape[-1] else []
            r = y[ok] - (x[ok][:, chosen] @ np.linalg.lstsq(x[ok][:, chosen], y[ok], rcond=None)[0] if chosen else 0.0)
            left[lag - 1, agent] += float(r @ r)
    best = np.argmin(left, axis=0)
    gain = n * np.log(np.maximum(left[0], 1e-300) / np.maximum(left[best, [0, 1]], 1e-300)) - np.log(max(n, 2))
    return tuple(int(b) + 1 if g > 2.0 else 1 for b, g in zip(best, gain, strict=True))  # type: ignore[return-value]


def discover(log_fit: EpisodeLog | ObservedLog, log_ho: EpisodeLog | ObservedLog, model: ModelParams, floor: np.ndarray,
             min_closure: float, alpha: float) -> dict:  # fmt: skip
    """The discovered terms and the tests of the remaining gap, on held-out episodes. ``floor`` holds
    the model's residuals on data it simulated itself for the same episodes (``gap.floor_residuals``).

    Two tests; either one makes the remaining gap significant:
    - it exceeds the floor: per-episode gaps above the self-simulated ones (paired, one-sided), by
      at least ``min_closure`` of what remains;
    - it is predictable: the library's terms close at least ``min_closure`` of it, significantly."""
    fit_r, ho_r = misses(log_fit, model), misses(log_ho, model)
    lags = _lags(fit_r)
    if lags != (1, 1):
        fit_r = dataclasses.replace(fit_r, library=library(fit_r.steps, lags))
        ho_r = dataclasses.replace(ho_r, library=library(ho_r.steps, lags))
    agent_of = {t: AGENTS.index(t.split(".")[0]) for t in TARGETS}
    gap0 = gap(ho_r.res)
    entries, preds = [], {}
    for target in TARGETS:
        found = _formula_of(target, agent_of[target], fit_r, ho_r, gap0, min_closure, lags[agent_of[target]])
        if found is not None:
            entries.append(found[0])
            preds[target] = found[1]
    entries.sort(key=lambda e: -e["heldout_closure"])
    return {"discovered": entries, "remaining_gap": _remaining_gap(log_ho, ho_r, floor, preds, gap0, min_closure, alpha)}


def _formula_of(target: str, agent: int, fit_r: Residuals, ho_r: Residuals, gap0: float, min_closure: float,
                lag: int) -> tuple[dict, np.ndarray] | None:  # fmt: skip
    """The formula found for one target on the fitting episodes and its held-out prediction (None: nothing to report);
    ``lag``: how far back the libraries' ``*_prev`` terms read."""
    kind = target.split(".")[1]
    yf, yh = fit_r.miss[target], ho_r.miss[target]
    xf, xh = fit_r.library[kind][:, agent], ho_r.library[kind][:, agent]
    okf = np.isfinite(yf) & np.isfinite(xf).all(axis=-1)  # a lagged term reaches back past where the states begin
    if okf.sum() < 2 * xf.shape[-1] or np.isfinite(yh).sum() < 2:
        return None
    chosen = _select(xf[okf], yf[okf], yf.shape[1])
    if not chosen:
        return None
    okf = np.isfinite(yf) & np.isfinite(xf[..., chosen]).all(axis=-1)  # the formula's own terms decide from here
    okh = np.isfinite(yh) & np.isfinite(xh[..., chosen]).all(axis=-1)
    if okh.sum() < 2:
        return None
    beta, *_ = np.linalg.lstsq(xf[okf][:, chosen], yf[okf], rcond=None)
    pred = np.where(okh, xh[:, :, chosen] @ beta, 0.0)
    sse0 = float(np.sum(yh[okh] ** 2))
    sse1 = float(np.sum((yh[okh] - pred[okh]) ** 2))
    n = yh.shape[1]  # BIC counts episodes: the steps of one episode are not independent
    delta_bic = n * np.log(max(sse0, 1e-300) / max(sse1, 1e-300)) - len(chosen) * np.log(n)
    closure = 1.0 - gap(_corrected(ho_r, {target: pred})) / gap0 if gap0 > 0 else 0.0
    own = 1.0 - sse1 / sse0 if sse0 > 0 else 0.0  # of this variable's own held-out miss
    coef = {LIBRARY[kind][c]: float(b) for c, b in zip(chosen, beta, strict=True)}
    # positive evidence, or (on few episodes, where BIC's per-term price in episodes is high) any evidence for a
    # formula that closes a material share of its variable's own held-out miss
    if (delta_bic > 2 or (delta_bic > 0 and own >= min_closure)) and closure >= TRACE:
        lagged = {"lag": lag} if lag != 1 and any(t.endswith("_prev") for t in coef) else {}
        return ({"variable": target, "formula": formula(target, coef, lag), "coefficients": coef, **lagged,
                 "heldout_closure": float(closure), "variable_closure": float(own),
                 "support": _support(delta_bic, closure, own, min_closure),
                 "delta_bic": float(delta_bic)}, pred)  # fmt: skip
    return None


def _remaining_gap(log_ho: EpisodeLog | ObservedLog, ho_r: Residuals, floor: np.ndarray, preds: dict[str, np.ndarray],
                   gap0: float, min_closure: float, alpha: float) -> RemainingGap:  # fmt: skip
    """The tests of the gap the found formulas leave: does it exceed the floor, do they predict it."""
    after = _corrected(ho_r, preds)
    total = 1.0 - gap(after) / gap0 if gap0 > 0 else 0.0
    eps = episode_gaps(ho_r.res)
    p_pred = paired_p(eps, episode_gaps(after))
    floor_eps = episode_gaps(floor)
    if isinstance(log_ho, ObservedLog):  # the floor's episodes are fresh ones, not these: unpaired
        p_excess = float(stats.mannwhitneyu(eps, floor_eps, alternative="greater").pvalue) if len(eps) else 1.0
    else:
        p_excess = paired_p(eps, floor_eps)  # one-sided: the physics episodes leave more than the floor
    excess = float(1.0 - floor_eps.sum() / eps.sum()) if eps.sum() > 0 else 0.0  # as many floor episodes as logged
    n_tr = int(np.isfinite(ho_r.res[:OBS]).sum())
    exceeds = p_excess < alpha / 2 and excess >= min_closure
    predictable = p_pred < alpha / 2 and total >= min_closure
    return RemainingGap(
        one_step_rms=float(np.sqrt(gap0 / max(n_tr, 1))),
        floor=float(np.sqrt(gap(floor) / max(int(np.isfinite(floor[:OBS]).sum()), 1))),
        p_value=min(1.0, 2.0 * min(p_excess, p_pred)),  # either test, Bonferroni over the two
        excess_share=excess,
        excess_p_value=p_excess,
        predictable_share=float(total),
        predictable_p_value=p_pred,
        unpredictable_rms=float(np.sqrt(gap(after) / max(n_tr, 1))),
        significant=bool(exceeds or predictable),
    )


def _select(x: np.ndarray, y: np.ndarray, episodes: int) -> list[int]:
    """Forward selection of at most ``MAX_TERMS`` columns: each round adds the column that lowers the squared
    error most, while that buys positive evidence in BIC counted over episodes (the steps of one episode are not
    independent)."""
    chosen: list[int] = []
    sse = float(y @ y)
    penalty = np.log(max(episodes, 2))
    while len(chosen) < min(MAX_TERMS, x.shape[1]) and sse > 0:
        best, best_sse = -1, sse
        for j in range(x.shape[1]):
            if j in chosen or not np.any(x[:, j]):
                continue
            cols = [*chosen, j]
            beta, *_ = np.linalg.lstsq(x[:, cols], y, rcond=None)
            r = y - x[:, cols] @ beta
            if (e := float(r @ r)) < best_sse:
                best, best_sse = j, e
        if best < 0 or episodes * np.log(sse / max(best_sse, 1e-300)) - penalty <= 2.0:
            break
        chosen.append(best)
        sse = best_sse
    return chosen
