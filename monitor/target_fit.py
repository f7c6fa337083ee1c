"""The target's dynamics from its measured track alone: simulated moments.

A deployment never records the target's commands, so its one-step motion cannot be replayed (see
:mod:`monitor.estimate`). What its track does show are the shapes its commands leave: how far it turns in a step
(a turn limit caps it), and how its speed changes from one step to the next (a lag spreads a change over
several steps, so successive changes correlate). The target's lag and turn limit are chosen so that the model's
own episodes, the same strategies seen through the same pose tracker, leave the same statistics; common random
numbers make that a smooth function of them. Intervals come from the sandwich: the statistics' bootstrap
covariance over the logged episodes (plus the simulation's own, over ``SIMULATED`` times as many) through the
statistics' slopes, widened by the misfit where the model cannot reproduce the statistics at all. A parameter whose
interval is wider than its range keeps the model's value.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from ..agents.rules import Strategy
from ..agents.settings import DecisionSettings
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.task import TARGET, wrap_angle
from .fitting import SPACE, effect_params, with_effects
from .gap import simulate
from .observation import ObservedLog, observe
from .replay import EpisodeLog

TURN_Q = (0.5, 0.75, 0.9, 0.95, 0.98)
CHANGE_Q = (0.5, 0.75, 0.9)
SIMULATED = 4
START_LAGS = (0.25, 1.0, 3.0)
BOOT = 200
PARAMS = (("speed_lag", 1), ("turn_rate_limit", 1))  # (effect, index of its target parameter)


def statistics(log: ObservedLog, episodes: np.ndarray | None = None) -> np.ndarray:
    """The target track's statistics: quantiles of its turn per step (deg), of its change of speed per step, and
    the correlation of successive changes; from the steps whose poses were both measured."""
    pose = log.pose[:, TARGET] if episodes is None else log.pose[:, TARGET][:, episodes]
    ok = np.isfinite(pose[1:, :, 0]) & np.isfinite(pose[:-1, :, 0])
    turn = np.abs(np.rad2deg(wrap_angle(pose[1:, :, 2] - pose[:-1, :, 2])))[ok]
    speed = np.hypot(*(pose[1:, :, :2] - pose[:-1, :, :2]).transpose(2, 0, 1))
    change = speed[1:] - speed[:-1]
    both = np.isfinite(change[1:]) & np.isfinite(change[:-1])
    a, b = change[1:][both], change[:-1][both]
    corr = float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and a.std() > 0 and b.std() > 0 else 0.0
    good = np.isfinite(change)
    return np.concatenate([np.quantile(turn, TURN_Q) if len(turn) else np.zeros(len(TURN_Q)),
                           np.quantile(np.abs(change[good]), CHANGE_Q) if good.any() else np.zeros(len(CHANGE_Q)),
                           [100.0 * corr]])  # fmt: skip


def fit_target(log: ObservedLog, strategies: list[Strategy], task: TaskParams, target: TargetSpeed, model: ModelParams,
               decision: DecisionSettings | None, rng: np.random.Generator) -> tuple[ModelParams, dict]:  # fmt: skip
    """``model`` with its target's lag and turn limit fitted to the track (where the model has them), and the
    record: values, 95% intervals, the statistics."""
    names = [(nm, j) for nm, j in PARAMS if effect_params(model, nm) is not None]
    if not names:
        return model, {}
    seed = int(rng.integers(2**63))  # the common random numbers of every simulation below
    strategy = np.repeat(log.strategy, SIMULATED)
    lo = np.array([SPACE[nm][j].lo for nm, j in names])
    hi = np.array([SPACE[nm][j].hi for nm, j in names])

    def put(x: np.ndarray) -> ModelParams:
        values = {nm: effect_params(model, nm).copy() for nm, _ in names}
        for (nm, j), v in zip(names, np.clip(x, lo, hi), strict=True):
            values[nm][j] = v
        return with_effects(model, values)

    def simulated(x: np.ndarray) -> np.ndarray:
        r = np.random.default_rng(seed)
        out = simulate(strategy, strategies, task, target, put(x), decision, r, trace=True)
        sim = EpisodeLog.from_rollout(out, strategy, np.zeros((len(strategy), 0)))
        return statistics(observe(sim, log.observation, r))

    observed = statistics(log)
    boot = np.array([statistics(log, rng.integers(0, log.n, log.n)) for _ in range(BOOT)])
    cov = np.cov(boot.T) * (1.0 + 1.0 / SIMULATED)  # the logged episodes' sampling, and the simulation's
    scale = np.sqrt(np.clip(np.diag(cov), 1e-12, None))
    cost = lambda x: (simulated(x) - observed) / scale
    x0 = min(_starts(model, names, observed, lo, hi), key=lambda x: float(np.sum(cost(x) ** 2)))
    r = optimize.least_squares(cost, x0, bounds=(lo, hi), diff_step=0.05, max_nfev=40)
    sd, misfit = _sd(r, scale, cov, observed)
    # a parameter the track does not pin down (an interval wider than its range) keeps the model's value: a flat
    # or two-moded cost (12 episodes in the model monitor's window gave a lag of 10.5 [-0.1, 21.1]) is no evidence
    given = np.array([effect_params(model, nm)[j] for nm, j in names], float)
    pinned = np.isfinite(sd) & (2 * 1.96 * sd <= hi - lo)
    kept = [f"{nm}.{SPACE[nm][j].name}" for (nm, j), p in zip(names, pinned, strict=True) if not p]
    x = np.where(pinned, r.x, given)
    fitted = put(x)
    return fitted, _record(names, x, sd, observed, r.fun * scale + observed, misfit, kept)


def _starts(model: ModelParams, names: list[tuple[str, int]], observed: np.ndarray, lo: np.ndarray,
            hi: np.ndarray) -> list[np.ndarray]:  # fmt: skip
    """The fit's candidate starts (the least costly is taken): a turn limit at the largest turns the track shows
    (one that does not bind has no slope), and lags from quick to slow (the model's own among them)."""
    starts = []
    for lag in (effect_params(model, "speed_lag")[1] if ("speed_lag", 1) in names else None, *START_LAGS):
        x = np.array([effect_params(model, nm)[j] for nm, j in names], float)
        for k, (nm, _) in enumerate(names):
            if nm == "turn_rate_limit":
                x[k] = observed[len(TURN_Q) - 1] * 1.02
            elif lag is not None:
                x[k] = lag
        starts.append(np.clip(x, lo, hi))
    return starts


def _sd(r: optimize.OptimizeResult, scale: np.ndarray, cov: np.ndarray, observed: np.ndarray) -> tuple[np.ndarray, float]:
    """The parameters' standard errors from the sandwich, widened by the misfit; and the misfit per degree of freedom."""
    jac = np.asarray(r.jac) * scale[:, None]  # d statistics / d parameters
    sd = np.full(len(r.x), np.inf)  # a parameter the statistics do not move (a limit that never binds): unbounded
    live = np.abs(jac / scale[:, None]).max(axis=0) > 1e-6
    if live.any():
        j, w = jac[:, live], np.diag(1.0 / scale**2)
        bread = np.linalg.pinv(j.T @ w @ j)
        sd[live] = np.sqrt(np.clip(np.diag(bread @ j.T @ w @ cov @ w @ j @ bread), 0.0, None))
    # where the model cannot reproduce the track's statistics (its turns are not the target's, say), the misfit is
    # part of the uncertainty: the intervals widen by the root of the misfit per degree of freedom (a dispersion)
    misfit = float(np.sum(r.fun**2)) / max(len(observed) - len(r.x), 1)
    sd *= np.sqrt(max(misfit, 1.0))
    return sd, misfit


def _record(names: list[tuple[str, int]], x: np.ndarray, sd: np.ndarray, observed: np.ndarray, fitted: np.ndarray,
            misfit: float, kept: list[str]) -> dict:  # fmt: skip
    """The fit's record: the values, their 95% intervals, the statistics observed and ``fitted``, the misfit."""
    return {"params": {f"{nm}.{SPACE[nm][j].name}": round(float(v), 4) for (nm, j), v in zip(names, x, strict=True)},
            "intervals": {f"{nm}.{SPACE[nm][j].name}": [round(float(v - 1.96 * s), 4), round(float(v + 1.96 * s), 4)]
                          for (nm, j), v, s in zip(names, x, sd, strict=True)},
            "statistics": {"observed": np.round(observed, 3).tolist(), "fitted": np.round(fitted, 3).tolist()},
            "misfit": round(misfit, 3), "kept": kept,
            "method": "simulated moments of the target's measured track"}  # fmt: skip
