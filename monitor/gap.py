"""Measures of the gap between logged physics episodes and a model's one-step predictions:
one number, per episode, per variable, per situation, and at the level of the task's payoff."""

from __future__ import annotations

import numpy as np
from scipy import stats

from ..agents.decision import DecisionMaker
from ..agents.rules import Strategy
from ..agents.settings import DecisionSettings
from ..world.model import KinematicModel
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.rollout import Outcome, rollout
from ..world.task import EpisodeNoise, draw_noise
from .estimate import residuals
from .observation import ObservedLog, observe
from .replay import LEVELS, VARIABLES, EpisodeLog

OBS = len(VARIABLES) - 1  # the row of the range reading


def gap(res: np.ndarray) -> float:
    """One number for a residual array (variables, T, N): squared motion errors, plus the
    systematic part of the range reading (its noise is not a model error)."""
    motion = np.nansum(res[:OBS] ** 2)
    obs = res[OBS][np.isfinite(res[OBS])]
    return float(motion + (len(obs) * obs.mean() ** 2 if len(obs) else 0.0))


def episode_gaps(res: np.ndarray) -> np.ndarray:
    """(N,) the gap of each episode on its own: the unit of the paired tests, since steps of one
    episode are not independent of each other."""
    motion = np.nansum(res[:OBS] ** 2, axis=(0, 1))
    r = res[OBS]
    ok = np.isfinite(r)
    n = ok.sum(axis=0)
    s = np.where(ok, r, 0.0).sum(axis=0)
    return motion + np.where(n > 0, s**2 / np.maximum(n, 1), 0.0)


def transitions(res: np.ndarray) -> int:
    return int(np.isfinite(res[:OBS]).sum())


def rms(res: np.ndarray) -> float:
    return float(np.sqrt(gap(res) / max(transitions(res), 1)))


def by_variable(res: np.ndarray) -> dict[str, float]:
    g = []
    for v in range(len(VARIABLES)):
        r = res[v][np.isfinite(res[v])]
        g.append(float(len(r) * r.mean() ** 2) if v == OBS and len(r) else float(np.sum(r**2)))
    total = sum(g)
    return {name: (x / total if total else 0.0) for name, x in zip(VARIABLES, g, strict=True)}


def where(res: np.ndarray, sit: dict[str, np.ndarray], rng: np.random.Generator, n_boot: int) -> list[dict]:
    """Each (variable, situation) cell's share of the total gap, with bootstrap (episode) intervals."""
    n_ep = res.shape[2]
    agent_of = [0, 0, 0, 0, 1, 1, 1, 1, 0]
    cells = []
    for v, name in enumerate(VARIABLES):
        r = res[v]
        for factor, codes in sit.items():
            c = codes[:, agent_of[v]]
            for lvl, label in enumerate(LEVELS[factor]):
                m = (c == lvl) & np.isfinite(r)
                if v == OBS:
                    cells.append((name, f"{factor}={label}", np.where(m, r, 0.0).sum(axis=0), m.sum(axis=0)))
                else:
                    cells.append((name, f"{factor}={label}", np.where(m, r**2, 0.0).sum(axis=0), None))

    def shares(ep: np.ndarray) -> np.ndarray:
        vals = []
        for _, _, per_ep, count in cells:
            if count is None:
                vals.append(per_ep[ep].sum())
            else:
                n = count[ep].sum()
                vals.append(per_ep[ep].sum() ** 2 / n if n else 0.0)
        vals = np.array(vals)
        per_var = vals.reshape(len(VARIABLES), -1)
        grand = per_var[:, : len(LEVELS["turn"])].sum()  # every factor partitions the same total
        return vals / grand if grand > 0 else vals * 0.0

    point = shares(np.arange(n_ep))
    boot = np.array([shares(rng.integers(0, n_ep, n_ep)) for _ in range(n_boot)]) if n_boot else None
    out = []
    for i, (name, s, _, _) in enumerate(cells):
        item = {"variable": name, "situation": s, "share": float(point[i])}
        if boot is not None:
            lo, hi = np.percentile(boot[:, i], [2.5, 97.5])
            item["ci"] = [float(lo), float(hi)]
        out.append(item)
    out.sort(key=lambda d: -d["share"])
    return out


def separating_cells(res_a: np.ndarray, res_b: np.ndarray, sit: dict[str, np.ndarray], strategy: np.ndarray,
                     names: list[str]) -> dict:  # fmt: skip
    """Where two models' one-step predictions differ most: the (variable, situation) cell holding
    far more of their squared difference than of the transitions (share minus the cell's share of
    the transitions), and the strategy whose episodes would tell them apart."""
    d = np.nan_to_num(res_a[:OBS] - res_b[:OBS]) ** 2  # (variables, T, N)
    total = d.sum()
    agent_of = [0, 0, 0, 0, 1, 1, 1, 1]
    best = {"variable": "", "situation": "", "share": 0.0, "transitions": 0.0}
    score = -np.inf
    for v in range(OBS):
        for factor, codes in sit.items():
            c = codes[:, agent_of[v]]
            for lvl, label in enumerate(LEVELS[factor]):
                cell = c == lvl
                share = float(d[v][cell].sum() / total) if total > 0 else 0.0
                frac = float(cell.mean()) / OBS
                if share - frac > score:
                    score = share - frac
                    best = {"variable": VARIABLES[v], "situation": f"{factor}={label}", "share": share, "transitions": frac}
    per_strategy = np.array([d[:, :, strategy == g].sum() / max((strategy == g).sum(), 1) for g in range(len(names))])
    best["strategy"] = names[int(np.argmax(per_strategy))] if len(per_strategy) else None
    return best


def paired_p(before: np.ndarray, after: np.ndarray) -> float:
    """One-sided Wilcoxon signed-rank test over episodes that ``after`` has smaller gaps than
    ``before``. Ranks, not means: an effect shows strongly in some episodes and hardly in others
    (a turn limit only where the strategy turns hard), and with the few episodes a monitor has, a
    t-test on such heavy tails has little power. Exact for small samples.

    >>> round(paired_p(np.arange(1.0, 11.0), np.zeros(10)), 6)  # 10 of 10 improve: 2^-10
    0.000977
    """
    d = np.asarray(before, float) - np.asarray(after, float)
    d = d[d != 0]
    if len(d) == 0:
        return 1.0
    exact = len(d) <= 25 and len(np.unique(np.abs(d))) == len(d)  # scipy would resample with ties: slow
    return float(stats.wilcoxon(d, alternative="greater", method="exact" if exact else "approx").pvalue)


def floor_residuals(log: EpisodeLog | ObservedLog, strategies: list[Strategy], task: TaskParams, target: TargetSpeed,
                    model: ModelParams, decision: DecisionSettings | None = None,
                    rng: np.random.Generator | None = None) -> np.ndarray:  # fmt: skip
    """The residuals (variables, T, N) of ``model`` against data it made itself. A model that is right leaves no
    more than this on the physics episodes (sensor noise, mostly; in a deployment's log, the pose tracker's too).

    With the simulator's log: the logged episodes replayed in the model (same strategies, same draws of the task's
    randomness), then diagnosed. A deployment's log has no draws: the model plays the same strategies with fresh
    draws, seen through the same pose tracker, then diagnosed as the log is (a parametric bootstrap; ``rng``
    draws them)."""
    if isinstance(log, ObservedLog):
        out = simulate(log.strategy, strategies, task, target, model, decision, rng, trace=True)
        sim = EpisodeLog.from_rollout(out, log.strategy, np.zeros((log.n, 0)))
        return residuals(observe(sim, log.observation, rng), model)
    out = replay(log, strategies, task, target, model, decision, rng, trace=True)
    return residuals(EpisodeLog.from_rollout(out, log.strategy, log.noise_u), model)


def simulate(strategy: np.ndarray, strategies: list[Strategy], task: TaskParams, target: TargetSpeed, model: ModelParams,
             decision: DecisionSettings | None, rng: np.random.Generator | None, trace: bool = False) -> Outcome:  # fmt: skip
    """Episodes in the model with fresh draws from ``rng``, episode ``i`` played by ``strategies[strategy[i]]``."""
    if rng is None:
        raise ValueError("fresh model episodes (a deployment's record has no draws to replay) need a generator")
    dm = DecisionMaker(strategies, decision or DecisionSettings())
    policy = dm.policy(np.asarray(strategy), task.steps, rng if dm.needs_rng else None)
    return rollout(KinematicModel(model), policy, task, target, draw_noise(rng, len(strategy), task.steps), trace)


def replay(log: EpisodeLog, strategies: list[Strategy], task: TaskParams, target: TargetSpeed, model: ModelParams,
           decision: DecisionSettings | None = None, rng: np.random.Generator | None = None,
           trace: bool = False) -> Outcome:  # fmt: skip
    """The logged episodes played again in the model, closed loop: the same strategies and the same draws."""
    dm = DecisionMaker(strategies, decision or DecisionSettings())
    policy = dm.policy(log.strategy, task.steps, rng if dm.needs_rng else None)
    return rollout(KinematicModel(model), policy, task, target, EpisodeNoise(log.noise_u), trace)


SIMULATED = 4  # a deployment's task gap: model episodes per logged episode of each strategy


def task_gap(log: EpisodeLog | ObservedLog, strategies: list[Strategy], task: TaskParams, target: TargetSpeed,
             model: ModelParams, decision: DecisionSettings | None = None,
             rng: np.random.Generator | None = None) -> dict:  # fmt: skip
    """Payoff in the model vs the physics world, per strategy. With the simulator's log, on the same episodes
    (same draws). A deployment's log has none: the model's payoffs come from ``SIMULATED`` times as many fresh
    episodes of each strategy, and the gap gets a 95% interval from a bootstrap over the episodes of both."""
    observed = isinstance(log, ObservedLog)
    if observed:
        strategy = np.repeat(log.strategy, SIMULATED)
        pay = simulate(strategy, strategies, task, target, model, decision, rng).payoff
    else:
        strategy = log.strategy
        pay = replay(log, strategies, task, target, model, decision, rng).payoff
    groups = [g for g in range(len(strategies)) if (log.strategy == g).any()]
    model_eps = [pay[strategy == g] for g in groups]
    phys_eps = [log.payoff[log.strategy == g] for g in groups]
    mp, pp = np.array([x.mean() for x in model_eps]), np.array([x.mean() for x in phys_eps])
    rho = float(stats.spearmanr(mp, pp).statistic) if len(mp) > 2 and np.ptp(mp) > 0 and np.ptp(pp) > 0 else None
    out = {"model": mp.tolist(), "physics": pp.tolist(), "gap": float(np.mean(np.abs(mp - pp))) if len(mp) else 0.0,
           "rank_correlation": rho}  # fmt: skip
    if observed and len(mp):
        gaps = np.mean([np.abs(_resampled_means(m, rng) - _resampled_means(p, rng)) for m, p in
                        zip(model_eps, phys_eps, strict=True)], axis=0)  # fmt: skip
        out["ci"] = np.percentile(gaps, [2.5, 97.5]).tolist()
    return out


BOOT = 400  # bootstrap resamples of the task gap


def _resampled_means(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(BOOT,) means of bootstrap resamples of ``x``."""
    return x[rng.integers(0, len(x), (BOOT, len(x)))].mean(axis=1)
