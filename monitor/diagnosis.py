"""The sim-to-real gap: where it lies, which unmodelled effect causes it, how far it shrinks.

Everything is computed from an :class:`~monitor.replay.EpisodeLog` of physics episodes and the
task's definition, split by episode into fitting and held-out halves. Candidates are the
extensions of the kinematic model's catalogue. Forward selection adds, one round at a time, the
candidate with the lowest held-out gap, if

- it is significant: the larger of two p-values, a paired test of the per-episode gaps (episodes
  are independent, the steps of one episode are not) and the likelihood ratio, whose law is a
  mixture of chi-squares when the effect is absent at a bound of its range (drag 0: half
  chi-square with no degree of freedom, half with one); Holm's correction over the round's
  candidates; and
- it is material: it closes at least ``min_closure`` of the gap that remains.

"Explained" means that what remains is noise: no term of a sparse library of state features
(:mod:`monitor.discovery`) predicts a material share of it on held-out episodes. Candidates the
data cannot tell apart are reported as inseparable, with the situation that would separate them.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from math import comb

import numpy as np
from scipy import stats
from threadpoolctl import threadpool_limits

from ..agents.rules import Strategy
from ..agents.settings import DecisionSettings
from ..world.errors import InputError
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.residual_terms import LAG, Residual, from_coefficients
from .config import DiagnosisConfig, heldout_needed
from .discovery import discover
from .estimate import observed_k_step, residuals, states
from .fitting import (
    CANDIDATES,
    SPACE,
    Fit,
    bounded_nulls,
    effect_params,
    effect_summary,
    fit,
    fit_residual,
    model_with,
    with_effects,
    without,
)
from .gap import (
    by_variable,
    episode_gaps,
    floor_residuals,
    gap,
    paired_p,
    separating_cells,
    task_gap,
    transitions,
    where,
)
from .observation import ObservedLog
from .replay import EpisodeLog, k_step, situations
from .target_fit import fit_target
from .verdict import Power, RemainingGap, Selection, Verdict

FIT_THREADS = min(2, os.cpu_count() or 1)  # a round's candidate fits side by side (the results do not depend on it)
# Least squares' SVDs here are small (thousands x a few), so BLAS threads gain nothing inside one fit, and beside the
# fit threads (or a study's processes) they oversubscribe the cores: `anytime diagnose normal` took 35.6 s with
# OpenBLAS's default threads and 16.9 s with one, on 2 cores, for the same bytes.
# The limit is the process's: two diagnoses at once belong in two processes (as the studies run them), not two threads.
ONE_BLAS_THREAD = threadpool_limits.wrap(limits=1, user_api="blas")


def lr_p_value(lr: float, k: int, bounded: int) -> float:
    """p-value of a likelihood ratio for ``k`` parameters, ``bounded`` of them absent at a bound:
    the mixture sum_j C(b, j) 2^-b chi2(k - b + j) (Self and Liang 1987)."""
    if lr <= 0:
        return 1.0
    b = bounded
    return float(sum(comb(b, j) * 0.5**b * (stats.chi2.sf(lr, k - b + j) if k - b + j > 0 else 0.0) for j in range(b + 1)))


def holm(p: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values."""
    order = np.argsort(p)
    m = len(p)
    out = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


@dataclass
class _Candidate:
    name: str
    fit: Fit
    res: np.ndarray  # held-out residuals
    gap: float
    episodes: np.ndarray  # held-out per-episode gaps
    p: float = 1.0
    p_lr: float = 1.0
    p_paired: float = 1.0
    p_holm: float = 1.0


def _round(log_fit: EpisodeLog, log_ho: EpisodeLog, base: ModelParams, current: dict, chosen: list[str],
           refit_base: list[str], remaining: list[str], cur_gap: float, cur_eps: np.ndarray) -> list[_Candidate]:  # fmt: skip
    """Every remaining candidate fitted (with the chosen effects refitted) and tested against the current model.
    The fits are independent, so they run on threads: the model's compiled step releases the GIL."""

    def one(cand: str) -> _Candidate:
        refit = [c for c in (*chosen, *refit_base) if c != cand]
        f = fit(log_fit, base, {k: v for k, v in current.items() if k != cand}, [cand, *refit])
        res = residuals(log_ho, with_effects(base, f.values))
        return _Candidate(cand, f, res, gap(res), episode_gaps(res))

    with ThreadPoolExecutor(max(1, min(FIT_THREADS, len(remaining)))) as pool:
        out = list(pool.map(one, remaining))  # in the candidates' order, whatever finished first
    for c in out:
        lr = transitions(c.res) * np.log(max(cur_gap, 1e-12) / max(c.gap, 1e-12))
        c.p_lr = lr_p_value(lr, len(SPACE[c.name]), bounded_nulls(c.name))
        c.p_paired = paired_p(cur_eps, c.episodes)
        c.p = max(c.p_lr, c.p_paired)
    for c, q in zip(out, holm([c.p for c in out]), strict=True):
        c.p_holm = q
    return sorted(out, key=lambda c: c.gap)


def _row(c: _Candidate, gap0: float, cur_gap: float, chosen: list[str], floor: float) -> dict:
    return {
        "name": c.name,
        "params": {nm: np.round(c.fit.values[nm], 4).tolist() for nm in [c.name, *chosen] if nm in c.fit.values},
        "ci": {nm: np.round(v, 4).tolist() for nm, v in c.fit.ci.items()},
        "unidentifiable": c.fit.unidentifiable,
        "heldout_gap": c.gap,
        "closure": 1.0 - c.gap / gap0 if gap0 > 0 else 0.0,
        "step_closure": (cur_gap - c.gap) / (cur_gap - floor) if cur_gap > floor else 0.0,  # of what is above the floor
        "lr_p_value": c.p_lr,
        "paired_p_value": c.p_paired,
        "holm_p_value": c.p_holm,
    }


def _inseparable(best: _Candidate, others: list[_Candidate], cur_gap: float, floor: float, config: DiagnosisConfig,
                 log_ho: EpisodeLog, sit: dict, names: list[str], rng: np.random.Generator) -> list[dict]:  # fmt: skip
    """Other candidates of the round that close a material share too and are not significantly worse."""
    out = []
    for c in others:
        if cur_gap <= floor or (cur_gap - c.gap) / (cur_gap - floor) < config.min_closure:
            continue
        d = c.episodes - best.episodes
        p = 1.0 if np.ptp(d) == 0 else float(stats.ttest_1samp(d, 0.0).pvalue)
        if p < config.alpha:
            continue
        n = len(d)
        boot = [d[rng.integers(0, n, n)].sum() for _ in range(200)]
        out.append({
            "pair": [best.name, c.name],
            "heldout_gap": [best.gap, c.gap],
            "difference_ci": np.percentile(boot, [2.5, 97.5]).tolist(),  # of c's gap minus best's (episode bootstrap)
            "p_value": p,
            "params": {best.name: np.round(best.fit.values[best.name], 4).tolist(),
                       c.name: np.round(c.fit.values[c.name], 4).tolist()},
            "separated_by": separating_cells(best.res, c.res, sit, log_ho.strategy, names),
        })  # fmt: skip
    return out


def select(log_fit: EpisodeLog, log_ho: EpisodeLog, base: ModelParams, config: DiagnosisConfig, sit: dict,
           names: list[str], rng: np.random.Generator, floor: float = 0.0) -> Selection:  # fmt: skip
    """Forward selection from ``base`` (its own effects are refitted each round, and dropped at the
    end if they no longer matter); the final model and every round's record. ``floor`` is the gap
    a right model would leave (the self-simulated floor): materiality is judged above it."""
    res0 = residuals(log_ho, base)
    gap0 = gap(res0)
    refit_base = [nm for nm in CANDIDATES if effect_params(base, nm) is not None]
    current = {nm: effect_params(base, nm) for nm in refit_base}
    cur_gap, cur_eps, cur_res = gap0, episode_gaps(res0), res0
    chosen: list[str] = []
    rounds, first, inseparable = [], [], []
    intervals, unident = {}, []
    remaining = list(config.candidates)
    while remaining:
        cands = _round(log_fit, log_ho, base, current, chosen, refit_base, remaining, cur_gap, cur_eps)
        first = first or [_row(c, gap0, cur_gap, chosen, floor) for c in cands]
        best = cands[0]
        row = _row(best, gap0, cur_gap, chosen, floor)
        row["accepted"] = bool(best.p_holm < config.alpha and row["step_closure"] >= config.min_closure)
        rounds.append(row)
        if not row["accepted"]:
            break
        inseparable += _inseparable(best, cands[1:], cur_gap, floor, config, log_ho, sit, names, rng)
        chosen.append(best.name)
        current, cur_gap, cur_eps, cur_res = best.fit.values, best.gap, best.episodes, best.res
        intervals.update(best.fit.ci)
        unident = best.fit.unidentifiable
        remaining.remove(best.name)
    inseparable = [d for d in inseparable if d["pair"][1] not in chosen]  # both chosen: both are needed
    dropped = []
    while current:  # backward: an effect that no longer earns its place (gone from the world, or fitted to nothing)
        trials = []
        for nm in current:
            res = residuals(log_ho, model_with(base, {k: v for k, v in current.items() if k != nm}))
            g = gap(res)
            trials.append(((g - cur_gap) / (g - floor) if g > floor else 0.0, nm, g, res))
        worse, nm, g, res = min(trials, key=lambda x: x[0])
        if worse >= config.min_closure and paired_p(episode_gaps(res), cur_eps) < config.alpha:
            break
        dropped.append(nm)
        current = {k: v for k, v in current.items() if k != nm}
        cur_gap, cur_eps, cur_res = g, episode_gaps(res), res
    chosen = [c for c in chosen if c not in dropped]
    dropped = [d for d in dropped if d in refit_base]  # what the diagnosis removed from the model it was given
    final = with_effects(without(base, refit_base), current)
    return Selection(final, chosen, dropped, current, cur_gap, cur_res, rounds, first, inseparable, intervals, unident)


def decidability(heldout: int, candidates: int, alpha: float) -> dict:
    """Can the tests decide at all? A paired signed-rank test over ``heldout`` episodes gives no p-value
    below 2^-heldout (every episode improving), and Holm's correction over a round's ``candidates``
    asks for less than alpha / candidates: with fewer held-out episodes than that needs, "no
    significant gap" would be a statement about the sample size, not the model.

    >>> decidability(4, 11, 0.05)["decidable"], decidability(4, 11, 0.05)["episodes_needed"]
    (False, 16)
    """
    need = heldout_needed(candidates, alpha)
    return {"decidable": bool(heldout >= need), "heldout_episodes": int(heldout), "heldout_needed": need,
            "episodes_needed": 2 * need, "smallest_p": 0.5**heldout, "candidates": int(candidates), "alpha": alpha}  # fmt: skip


@ONE_BLAS_THREAD
def check(log_fit: EpisodeLog, log_ho: EpisodeLog, model: ModelParams, strategies: list[Strategy], task: TaskParams,
          target: TargetSpeed, config: DiagnosisConfig, decision: DecisionSettings | None = None,
          rng: np.random.Generator | None = None) -> dict:  # fmt: skip
    """Does ``model`` agree with the logged episodes? The remaining-gap tests alone (no fitting):
    cheap enough for the model monitor to run every few episodes. ``rng`` is needed only with a
    finite bid bias (conflict resolution by lot)."""
    floor = floor_residuals(log_ho, strategies, task, target, model, decision, rng)
    return discover(log_fit, log_ho, model, floor, config.min_closure, config.alpha)


def _with_target(sel: Selection, final: ModelParams, record: dict) -> Selection:
    """The selection's values and intervals with the target's parameters as :func:`fit_target` found them."""
    values, intervals = dict(sel.values), dict(sel.intervals)
    unident = [u for u in sel.unidentifiable if u not in record.get("intervals", {})]
    for key, iv in record.get("intervals", {}).items():
        nm, par = key.split(".")
        j = [p.name for p in SPACE[nm]].index(par)
        values[nm] = effect_params(final, nm)
        if nm not in intervals:  # an effect of the model given that no round refitted: only its target's interval
            intervals[nm] = np.full((len(SPACE[nm]), 2), [-np.inf, np.inf])
        intervals[nm] = np.array(intervals[nm], float).copy()
        intervals[nm][j] = iv
        if not np.isfinite(iv[1] - iv[0]) or iv[1] - iv[0] > SPACE[nm][j].hi - SPACE[nm][j].lo:
            unident.append(key)
    return dataclasses.replace(sel, final=final, values=values, intervals=intervals, unidentifiable=unident)


def _mean(x: np.ndarray) -> float:
    """The mean over the defined entries (a deployment's record leaves some undefined); NaN if none is."""
    ok = np.isfinite(x)
    return float(x[ok].mean()) if ok.any() else float("nan")


def _k_step(log: EpisodeLog | ObservedLog, model: ModelParams, k: int) -> np.ndarray:
    return observed_k_step(log, model, k) if isinstance(log, ObservedLog) else k_step(log, model, k)


def _check_steps(log_ho: EpisodeLog | ObservedLog) -> None:
    """Refuse a deployment's record of episodes too short to start the model from."""
    if isinstance(log_ho, ObservedLog) and log_ho.steps < 2:
        raise InputError(f"world.task.steps: {log_ho.steps}-step episodes give a record two poses each, and no velocity "
                         "to start the model from; a record needs episodes of at least 2 steps (or --privileged)")  # fmt: skip


def _check_transitions(log_fit: EpisodeLog | ObservedLog, log_ho: EpisodeLog | ObservedLog, n_ho: int, n_fit: int) -> None:
    """Refuse a deployment's record that leaves either half no step the model can judge."""
    if isinstance(log_ho, ObservedLog) and not (n_ho and n_fit):
        o = log_ho.observation
        raise InputError(f"monitor.observation: a pose every {o.pose_every} steps with {o.dropout:.0%} missing leaves "
                         f"{'no held-out' if not n_ho else 'no fitting'} step whose motion the model can judge in "
                         f"{log_fit.n + log_ho.n} episodes of {log_ho.steps} steps; log more episodes or poses")  # fmt: skip


def _selection(log_fit: EpisodeLog | ObservedLog, log_ho: EpisodeLog | ObservedLog, strategies: list[Strategy],
               task: TaskParams, target: TargetSpeed, base: ModelParams, config: DiagnosisConfig, rng: np.random.Generator,
               decision: DecisionSettings | None, sit: dict) -> tuple[Selection, ModelParams, dict]:  # fmt: skip
    """The catalogue's forward selection above the floor of ``base``, then (from a deployment's record) the
    target's dynamics fitted to its track: the selection, the model it ends with and the target's record."""
    names = [s.name for s in strategies]
    floor0 = gap(floor_residuals(log_ho, strategies, task, target, base, decision, rng))
    sel = select(log_fit, log_ho, base, config, sit, names, rng, floor0)
    final = sel.final
    target_fit = {}
    if isinstance(log_fit, ObservedLog):  # the target's dynamics: its motion is not replayed, its track is matched
        final, target_fit = fit_target(log_fit, strategies, task, target, final, decision, rng)
        sel = _with_target(sel, final, target_fit)
    return sel, final, target_fit


def _discovered_residual(log_fit: EpisodeLog | ObservedLog, final: ModelParams, discovered: list[dict]) -> dict[str, dict]:
    """The discovered terms as the model's residual extension, refitted through its step."""
    # what the model misses, added back: to its motion as found; to its range reading, the reading's residual is
    # reading minus the model's, so the model's reading gains minus what it misses
    found = {d["variable"]: ({t: -c for t, c in d["coefficients"].items()} if d["variable"].endswith("range_reading")
                             else d["coefficients"]) for d in discovered}  # fmt: skip
    for d in discovered:  # an agent's terms that read further back than the step before
        if "lag" in d:
            found[d["variable"].split(".")[0] + "." + LAG] = {"steps": d["lag"]}
    return fit_residual(log_fit, final, found)


def _verdict(sel: Selection, config: DiagnosisConfig, heldout: int, gap0: float, n_ho: int, remaining: RemainingGap,
             discovered: list[dict], kstep: tuple[np.ndarray, np.ndarray], tasks: tuple[dict, dict]) -> dict:  # fmt: skip
    """The verdict on the catalogue: the effects chosen, their values and intervals, whether the tests can decide,
    and how far the gap closes (``kstep``: the k-step errors before and after; ``tasks``: the task gaps)."""
    chosen = sel.chosen
    kb, ka = kstep
    tg0, tg1 = tasks
    rms0 = float(np.sqrt(gap0 / max(n_ho, 1)))
    pairs = [d["pair"] for d in sel.inseparable]
    power = decidability(heldout, len(config.candidates), config.alpha)
    closure = 1.0 - sel.gap / gap0 if gap0 > 0 else 0.0
    worse = sel.gap > gap0 * (1 + 1e-9)  # a model worse than the one given explains nothing
    return {
        "effects": chosen,
        "params": {nm: np.round(v, 4).tolist() for nm, v in sel.values.items() if nm in chosen},
        "model_params": {nm: np.round(v, 4).tolist() for nm, v in sel.values.items()},
        "intervals": {nm: np.round(v, 4).tolist() for nm, v in sel.intervals.items() if nm in chosen},
        "model_intervals": {nm: np.round(v, 4).tolist() for nm, v in sel.intervals.items() if nm in sel.values},
        "unidentifiable": sel.unidentifiable,
        "dropped": sel.dropped,
        "decidable": power["decidable"],
        "power": Power(**power),
        "explained": bool(chosen or sel.dropped) and not remaining.significant and not worse and power["decidable"],
        "significant_gap": bool(chosen or sel.dropped) or remaining.significant,
        "remaining_gap": remaining,
        "inseparable": pairs,
        "discovered": discovered,
        "closure": closure,
        "one_step_rms_before": rms0,
        "one_step_rms_after": float(np.sqrt(sel.gap / max(n_ho, 1))),
        "kstep_before": _mean(kb),
        "kstep_after": _mean(ka),
        "kstep_closure": 1.0 - _mean(ka) / _mean(kb) if _mean(kb) > 0 else 0.0,
        "task_gap_before": tg0["gap"],
        "task_gap_after": tg1["gap"],
        "rank_correlation_before": tg0["rank_correlation"],
        "rank_correlation_after": tg1["rank_correlation"],
    }


def _residual_verdict(found: dict, gap_r: float, sel_gap: float, floor_gap: float, n_ho: int, tg1: dict, tg2: dict | None) -> dict:
    """The verdict on the discovered residual: its terms, and how far it closes the gap the catalogue leaves."""
    return {
        "residual": found,  # the discovered terms as the model's residual extension (world.residual)
        "one_step_rms_residual": float(np.sqrt(gap_r / max(n_ho, 1))),
        # of what the catalogue's model leaves above its floor, the share the residual closes on held-out episodes
        "residual_closure": (sel_gap - gap_r) / (sel_gap - floor_gap) if found and sel_gap > floor_gap else 0.0,
        "task_gap_residual": tg1["gap"] if tg2 is None else tg2["gap"],
    }


@ONE_BLAS_THREAD
def diagnose(
    log_fit: EpisodeLog | ObservedLog,
    log_ho: EpisodeLog | ObservedLog,
    strategies: list[Strategy],
    task: TaskParams,
    target: TargetSpeed,
    base: ModelParams,
    config: DiagnosisConfig,
    rng: np.random.Generator,
    decision: DecisionSettings | None = None,
) -> dict:
    """The whole diagnosis: a dict whose ``verdict`` is a typed :class:`Verdict`, written as JSON through
    ``experiments.runtime.files.strict`` (see ``anytime diagnose``). A residual ``base`` carries is set aside:
    the catalogue is refitted, and the residual discovered again, from the logged episodes."""
    _check_steps(log_ho)
    base = dataclasses.replace(base, residual=Residual())
    res0 = residuals(log_ho, base)
    gap0 = gap(res0)
    n_ho, n_fit = transitions(res0), transitions(residuals(log_fit, base))
    _check_transitions(log_fit, log_ho, n_ho, n_fit)
    sit = situations(states(log_ho, base), task)
    sel, final, target_fit = _selection(log_fit, log_ho, strategies, task, target, base, config, rng, decision, sit)
    floor = floor_residuals(log_ho, strategies, task, target, final, decision, rng)
    disc = discover(log_fit, log_ho, final, floor, config.min_closure, config.alpha)
    remaining = disc["remaining_gap"]
    discovered = disc["discovered"] if remaining.significant else []  # beyond the catalogue only when it is needed
    found = _discovered_residual(log_fit, final, discovered)
    with_residual = dataclasses.replace(final, residual=from_coefficients(found))
    gap_r = gap(residuals(log_ho, with_residual)) if found else sel.gap
    floor_gap = gap(floor)
    tg2 = task_gap(log_ho, strategies, task, target, with_residual, decision, rng) if found else None
    kb, ka = _k_step(log_ho, base, config.k), _k_step(log_ho, final, config.k)
    tg0 = task_gap(log_ho, strategies, task, target, base, decision, rng)
    tg1 = task_gap(log_ho, strategies, task, target, final, decision, rng)
    return {
        "where": where(res0, sit, rng, config.bootstrap),
        "where_by_variable": by_variable(res0),
        "where_after": where(sel.res, sit, rng, 0)[:10],
        "candidates": sel.first,
        "selection": sel.rounds,
        "inseparable": sel.inseparable,
        "verdict": Verdict(
            **_verdict(sel, config, log_ho.n, gap0, n_ho, remaining, discovered, (kb, ka), (tg0, tg1)),
            **_residual_verdict(found, gap_r, sel.gap, floor_gap, n_ho, tg1, tg2),
        ),
        "task": {"before": tg0, "after": tg1},
        "mode": "observable" if isinstance(log_ho, ObservedLog) else "privileged",
        "target_fit": target_fit,
        "model": {"base": effect_summary(base), "final": effect_summary(final)},
        "transitions": {"fit": n_fit, "heldout": n_ho},
    }
