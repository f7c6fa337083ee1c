"""The sim-to-real gap: where it lies, which unmodelled effect causes it, how far it shrinks.

Everything is computed from an :class:`~monitor.replay.EpisodeLog` of physics episodes and the
task's definition. Candidates are the extensions of the kinematic model's effect catalogue;
each is fitted on the fitting episodes (``scipy.optimize.least_squares``, or a grid for the
integer delay) and scored on held-out episodes, where a likelihood-ratio test and BIC rank them.
Effects are added by forward selection while one closes a material share of what remains.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from ..agents.decision import DecisionMaker, DecisionSettings
from ..agents.rules import Strategy
from ..world import effects as E
from ..world.model import KinematicModel, ModelParams
from ..world.rollout import rollout
from ..world.task import EpisodeNoise, TargetSpeed, TaskParams
from .replay import LEVELS, VARIABLES, EpisodeLog, k_step, residuals, situations

OBS = len(VARIABLES) - 1  # the row of the range reading


@dataclass(frozen=True)
class Param:
    name: str
    lo: float
    hi: float
    start: float


SPACE: dict[str, tuple[Param, ...]] = {
    "speed_lag": (Param("tracker", 0.0, 20.0, 0.5), Param("target", 0.0, 20.0, 0.5)),
    "turn_rate_limit": (Param("tracker_deg", 1.0, 180.0, 90.0), Param("target_deg", 1.0, 180.0, 90.0)),
    "drag": (Param("coefficient", 0.0, 0.9, 0.05),),
    "current": (Param("vx", -500.0, 500.0, 0.0), Param("vy", -500.0, 500.0, 0.0)),
    "actuation_delay": (Param("steps", 0, 4, 0),),
    "lateral_slip": (Param("slip", 0.0, 0.99, 0.3),),
    "sensor_bias": (Param("range", -1500.0, 1500.0, 0.0),),
}
CANDIDATES = tuple(SPACE)


@dataclass(frozen=True)
class DiagnosisConfig:
    """How ``anytime diagnose`` (and the model monitor) log, fit and select (``diagnosis:`` in a scenario)."""

    candidates: tuple[str, ...] = field(default=CANDIDATES, metadata={"choices": CANDIDATES})
    episodes: int = field(default=400, metadata={"min": 4, "max": 100_000, "doc": "physics episodes logged"})
    random_strategies: int = field(default=5, metadata={"min": 0, "max": 100, "doc": "beside the defaults"})
    min_closure: float = field(default=0.2, metadata={"min": 0.0, "max": 1.0, "doc": "share of what remains"})
    alpha: float = field(default=0.01, metadata={"min": 0.0, "max": 1.0, "doc": "likelihood-ratio test level"})
    bootstrap: int = field(default=200, metadata={"min": 0, "max": 100_000})
    k: int = field(default=5, metadata={"min": 1, "max": 100, "doc": "open-loop horizon"})
    material_rms: float = field(default=15.0, metadata={"min": 0.0, "doc": "one-step RMS of a significant gap"})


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


def gap(res: np.ndarray) -> float:
    """One number for a residual array: squared motion errors, plus the systematic part of the
    range reading (its noise is not a model error)."""
    motion = np.nansum(res[:OBS] ** 2)
    obs = res[OBS][np.isfinite(res[OBS])]
    return float(motion + (len(obs) * obs.mean() ** 2 if len(obs) else 0.0))


def _vector(res: np.ndarray) -> np.ndarray:
    return np.nan_to_num(res.reshape(-1), nan=0.0)


@dataclass
class Fit:
    values: dict[str, np.ndarray]
    ci: dict[str, np.ndarray] = field(default_factory=dict)


def fit(log: EpisodeLog, base: ModelParams, fixed: dict[str, np.ndarray], names: list[str]) -> Fit:
    """Least-squares fit of the continuous parameters of ``names`` (a grid for a new delay; a
    delay already chosen stays as it is in ``fixed``)."""
    names = list(names)
    delays: list[int | None] = [None]
    if "actuation_delay" in names:
        names.remove("actuation_delay")
        if "actuation_delay" not in fixed:
            delays = list(range(int(SPACE["actuation_delay"][0].hi) + 1))
    best: Fit | None = None
    best_cost = np.inf
    for d in delays:
        extra = {} if d is None else {"actuation_delay": np.array([float(d)])}
        start, lo, hi = [], [], []
        for nm in names:
            cur = fixed.get(nm)
            for j, p in enumerate(SPACE[nm]):
                start.append(cur[j] if cur is not None else p.start)
                lo.append(p.lo)
                hi.append(p.hi)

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
            cost = gap(residuals(log, with_effects(base, values)))
            ci: dict[str, np.ndarray] = {}
        else:
            x0 = np.clip(np.array(start, float), lo, hi)
            r = optimize.least_squares(
                lambda x: _vector(residuals(log, with_effects(base, unpack(x)))), x0, bounds=(lo, hi),
                diff_step=1e-3, x_scale="jac", max_nfev=60,
            )  # fmt: skip
            values = unpack(r.x)
            cost = gap(residuals(log, with_effects(base, values)))
            ci = _intervals(r, names)
        if cost < best_cost:
            best_cost, best = cost, Fit(values, ci)
    assert best is not None
    return best


def _intervals(r: optimize.OptimizeResult, names: list[str]) -> dict[str, np.ndarray]:
    """95% intervals from the Jacobian at the optimum (residuals treated as Gaussian)."""
    j = r.jac
    dof = max(len(r.fun) - len(r.x), 1)
    s2 = float(r.fun @ r.fun) / dof
    try:
        cov = np.linalg.pinv(j.T @ j) * s2
        sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        sd = np.full(len(r.x), np.nan)
    out, i = {}, 0
    for nm in names:
        k = len(SPACE[nm])
        out[nm] = np.stack([r.x[i : i + k] - 1.96 * sd[i : i + k], r.x[i : i + k] + 1.96 * sd[i : i + k]], axis=1)
        i += k
    return out


def where(res: np.ndarray, sit: dict[str, np.ndarray], rng: np.random.Generator, n_boot: int) -> list[dict]:
    """Each (variable, situation) cell's share of the total gap, with bootstrap (episode) intervals."""
    n_ep = res.shape[2]
    # per episode and cell: the gap contribution (motion: squares; reading: residual sums for the bias part)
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


def by_variable(res: np.ndarray) -> dict[str, float]:
    g = []
    for v in range(len(VARIABLES)):
        r = res[v][np.isfinite(res[v])]
        g.append(float(len(r) * r.mean() ** 2) if v == OBS and len(r) else float(np.sum(r**2)))
    total = sum(g)
    return {name: (x / total if total else 0.0) for name, x in zip(VARIABLES, g, strict=True)}


def task_gap(log: EpisodeLog, strategies: list[Strategy], task: TaskParams, target: TargetSpeed, model: ModelParams,
             decision: DecisionSettings | None = None, rng: np.random.Generator | None = None) -> dict:  # fmt: skip
    """Payoff in the model vs the physics world, per strategy, on the same episodes."""
    noise = EpisodeNoise(log.noise_u)
    dm = DecisionMaker(strategies, decision or DecisionSettings())
    out = rollout(KinematicModel(model), dm.policy(log.strategy, task.steps, rng if dm.needs_rng else None), task, target,
                  noise)  # fmt: skip
    model_pay, phys_pay = [], []
    for g in range(len(strategies)):
        m = log.strategy == g
        if m.any():
            model_pay.append(float(out.payoff[m].mean()))
            phys_pay.append(float(log.payoff[m].mean()))
    mp, pp = np.array(model_pay), np.array(phys_pay)
    rho = float(stats.spearmanr(mp, pp).statistic) if len(mp) > 2 else float("nan")
    return {"model": model_pay, "physics": phys_pay, "gap": float(np.mean(np.abs(mp - pp))), "rank_correlation": rho}


def diagnose(
    log_fit: EpisodeLog,
    log_ho: EpisodeLog,
    strategies: list[Strategy],
    task: TaskParams,
    target: TargetSpeed,
    base: ModelParams,
    config: DiagnosisConfig,
    rng: np.random.Generator,
    decision: DecisionSettings | None = None,
) -> dict:
    """The whole diagnosis; a JSON-ready dict (see ``anytime diagnose``)."""
    res0 = residuals(log_ho, base)
    gap0 = gap(res0)
    n_ho = int(np.isfinite(res0[:OBS]).sum())
    n_fit = int(np.isfinite(residuals(log_fit, base)[:OBS]).sum())
    sit = situations(log_ho, task)
    fixed = {nm: v for nm in CANDIDATES if (v := effect_params(base, nm)) is not None}
    chosen: list[str] = []
    current_fixed = dict(fixed)
    current_gap = gap0
    first_round: list[dict] = []
    steps = []
    remaining = list(config.candidates)
    while remaining:
        round_ = []
        for cand in remaining:
            refit = [c for c in chosen if c != "actuation_delay"]
            fixed_now = {k: v for k, v in current_fixed.items() if k != cand}
            f = fit(log_fit, base, fixed_now, [cand, *refit])
            g = gap(residuals(log_ho, with_effects(base, f.values)))
            k = len(SPACE[cand])
            lr = n_ho * np.log(max(current_gap, 1e-12) / max(g, 1e-12))
            p = float(stats.chi2.sf(max(lr, 0.0), k))
            bic = n_ho * np.log(max(g, 1e-12) / n_ho) + (len(chosen) + k) * np.log(max(n_fit, 2))
            round_.append({
                "name": cand,
                "params": {nm: np.round(f.values[nm], 4).tolist() for nm in [cand, *chosen] if nm in f.values},
                "ci": {nm: np.round(v, 4).tolist() for nm, v in f.ci.items()},
                "heldout_gap": g,
                "closure": 1.0 - g / gap0 if gap0 > 0 else 0.0,
                "step_closure": 1.0 - g / current_gap if current_gap > 0 else 0.0,
                "lr_p_value": p,
                "criterion": float(bic),
                "_fit": f,
            })  # fmt: skip
        round_.sort(key=lambda d: d["heldout_gap"])
        if not first_round:
            first_round = round_
        best = round_[0]
        steps.append({k: v for k, v in best.items() if k != "_fit"})
        if best["step_closure"] >= config.min_closure and best["lr_p_value"] < config.alpha:
            chosen.append(best["name"])
            current_fixed = best["_fit"].values
            current_gap = best["heldout_gap"]
            remaining.remove(best["name"])
        else:
            break
    final = with_effects(base, current_fixed)
    res1 = residuals(log_ho, final)
    kb, ka = k_step(log_ho, base, config.k), k_step(log_ho, final, config.k)
    tg0 = task_gap(log_ho, strategies, task, target, base, decision, rng)
    tg1 = task_gap(log_ho, strategies, task, target, final, decision, rng)
    rms0 = float(np.sqrt(gap0 / max(n_ho, 1)))
    return {
        "where": where(res0, sit, rng, config.bootstrap),
        "where_by_variable": by_variable(res0),
        "where_after": where(res1, sit, rng, 0)[:10],
        "candidates": [{k: v for k, v in c.items() if k != "_fit"} for c in first_round],
        "selection": steps,
        "verdict": {
            "effects": chosen,
            "params": {nm: np.round(v, 4).tolist() for nm, v in current_fixed.items() if nm in chosen},
            "explained": bool(chosen),
            "significant_gap": bool(chosen) or rms0 >= config.material_rms,  # explained, or large anyway
            "closure": 1.0 - current_gap / gap0 if gap0 > 0 else 0.0,
            "one_step_rms_before": rms0,
            "one_step_rms_after": float(np.sqrt(current_gap / max(n_ho, 1))),
            "kstep_before": float(np.mean(kb)),
            "kstep_after": float(np.mean(ka)),
            "kstep_closure": float(1.0 - np.mean(ka) / np.mean(kb)) if np.mean(kb) > 0 else 0.0,
            "task_gap_before": tg0["gap"],
            "task_gap_after": tg1["gap"],
            "rank_correlation_before": tg0["rank_correlation"],
            "rank_correlation_after": tg1["rank_correlation"],
        },
        "task": {"before": tg0, "after": tg1},
        "model": {"base": effect_summary(base), "final": effect_summary(final)},
        "transitions": {"fit": n_fit, "heldout": n_ho},
    }


def effect_summary(model: ModelParams) -> dict:
    return {nm: effect_params(model, nm).round(4).tolist() for nm in CANDIDATES if effect_params(model, nm) is not None}
