"""Beyond the catalogue: what the remaining one-step residual still says about the world.

Per variable, a sparse linear model of what the model misses (the negated residual) over a small
library of state features (heading, speed, the commanded speed and turn, the commands of the step
before, and products), selected by BIC with least-angle regression (scikit-learn's
``LassoLarsIC``), refitted by least squares on the chosen terms and scored on held-out episodes.
A current the catalogue was not allowed to name comes back as constant position corrections
``tracker.dx``, ``tracker.dy``; a sensor bias as a constant on the range reading; drag as a speed
correction proportional to speed. The same held-out scoring is the test of the remaining gap: a
residual that no term predicts on held-out episodes is noise (the model's floor).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LassoLarsIC

from ..world.effects import delay_steps
from ..world.model import ModelParams
from ..world.task import wrap_angle
from .gap import OBS, episode_gaps, gap, paired_p
from .replay import AGENTS, EpisodeLog, applied_commands, one_step, residuals

BASE = ("cos_h", "sin_h", "v", "v_cmd", "turn", "v_cmd_prev", "turn_prev")
PRODUCTS = (
    ("v", "turn"), ("v_cmd", "turn"), ("v", "v_cmd"), ("v", "v"), ("v_cmd", "v_cmd"), ("turn", "turn"),
    ("cos_h", "v"), ("sin_h", "v"), ("cos_h", "v_cmd"), ("sin_h", "v_cmd"), ("cos_h", "turn"), ("sin_h", "turn"),
    ("v", "turn_prev"), ("v_cmd_prev", "turn_prev"),
)  # fmt: skip
TERMS = ("1", *BASE, *(f"{a}*{b}" if a != b else f"{a}^2" for a, b in PRODUCTS))
TARGETS = tuple(f"{a}.{v}" for a in AGENTS for v in ("dx", "dy", "heading", "speed")) + ("tracker.range_reading",)


@dataclass(frozen=True)
class Residuals:
    """What the model misses on one set of episodes, per target (T, N), and the library (T, 2, N, terms)."""

    miss: dict[str, np.ndarray]
    library: np.ndarray
    res: np.ndarray  # the (variables, T, N) residuals, for the gap


def library(log: EpisodeLog, model: ModelParams) -> np.ndarray:
    h_cmd, s_cmd = applied_commands(log, delay_steps(model.extensions))
    h = log.heading[:-1]
    v = np.hypot(log.vel[:-1, ..., 0], log.vel[:-1, ..., 1])
    # the command of the step before, as the policy gave it (the tracker's) or the task did (the target's)
    asked_turn = wrap_angle(log.cmd_heading - h)
    asked_turn[:, 0] = log.act_turn
    asked_speed = log.cmd_speed.copy()
    asked_speed[:, 0] = log.act_speed
    turn_prev, v_cmd_prev = np.zeros_like(h), v.copy()
    turn_prev[1:], v_cmd_prev[1:] = asked_turn[:-1], asked_speed[:-1]
    base = {
        "cos_h": np.cos(h), "sin_h": np.sin(h), "v": v, "v_cmd": s_cmd, "turn": wrap_angle(h_cmd - h),
        "v_cmd_prev": v_cmd_prev, "turn_prev": turn_prev,
    }  # fmt: skip
    cols = [np.ones_like(h)] + [base[b] for b in BASE] + [base[a] * base[b] for a, b in PRODUCTS]
    return np.stack(cols, axis=-1)


def misses(log: EpisodeLog, model: ModelParams) -> Residuals:
    res = residuals(log, model)
    err = one_step(log, model)["pos"] - log.pos[1:]  # (T, 2, N, 2) world frame
    miss = {}
    for a, ag in enumerate(AGENTS):
        miss[f"{ag}.dx"], miss[f"{ag}.dy"] = -err[:, a, :, 0], -err[:, a, :, 1]
        miss[f"{ag}.heading"], miss[f"{ag}.speed"] = -res[4 * a + 2], -res[4 * a + 3]
    miss["tracker.range_reading"] = -res[OBS]
    return Residuals(miss, library(log, model), res)


def _corrected(r: Residuals, log: EpisodeLog, pred: dict[str, np.ndarray]) -> np.ndarray:
    """The residual array after adding the predicted corrections of some targets."""
    res = r.res.copy()
    hd = log.heading[:-1]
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


def _support(delta_bic: float) -> str:
    """Kass and Raftery's bands for a difference in BIC."""
    return "strong" if delta_bic > 10 else "weak" if delta_bic > 2 else "none"


def _term_name(t: str) -> str:
    return {"1": ""}.get(t, t.replace("*", "·"))


def formula(target: str, coef: dict[str, float]) -> str:
    parts = [f"{c:+.4g}" + (f"·{_term_name(t)}" if t != "1" else "") for t, c in coef.items()]
    return f"missing {target} = " + (" ".join(parts).lstrip("+") if parts else "0")


def discover(log_fit: EpisodeLog, log_ho: EpisodeLog, model: ModelParams, floor: np.ndarray, min_closure: float,
             alpha: float) -> dict:  # fmt: skip
    """The discovered terms and the tests of the remaining gap, on held-out episodes. ``floor`` holds
    the model's residuals on data it simulated itself for the same episodes (``gap.floor_residuals``).

    Two tests; either one makes the remaining gap significant:
    - it exceeds the floor: per-episode gaps above the self-simulated ones (paired, one-sided), by
      at least ``min_closure`` of what remains;
    - it is predictable: the library's terms close at least ``min_closure`` of it, significantly."""
    fit_r, ho_r = misses(log_fit, model), misses(log_ho, model)
    agent_of = {t: AGENTS.index(t.split(".")[0]) for t in TARGETS}
    gap0 = gap(ho_r.res)
    entries, preds = [], {}
    for target in TARGETS:
        yf, yh = fit_r.miss[target], ho_r.miss[target]
        xf, xh = fit_r.library[:, agent_of[target]], ho_r.library[:, agent_of[target]]
        okf, okh = np.isfinite(yf), np.isfinite(yh)
        if okf.sum() < 2 * len(TERMS) or okh.sum() < 2:
            continue
        cols = [0] if target.endswith("range_reading") else list(range(len(TERMS)))  # a reading: a constant only
        chosen = _select(xf[okf][:, cols], yf[okf], cols)
        if not chosen:
            continue
        beta, *_ = np.linalg.lstsq(xf[okf][:, chosen], yf[okf], rcond=None)
        pred = np.where(okh, xh[:, :, chosen] @ beta, 0.0)
        sse0 = float(np.sum(yh[okh] ** 2))
        sse1 = float(np.sum((yh[okh] - pred[okh]) ** 2))
        n = yh.shape[1]  # BIC counts episodes: the steps of one episode are not independent
        delta_bic = n * np.log(max(sse0, 1e-300) / max(sse1, 1e-300)) - len(chosen) * np.log(n)
        closure = 1.0 - gap(_corrected(ho_r, log_ho, {target: pred})) / gap0 if gap0 > 0 else 0.0
        coef = {TERMS[c]: float(b) for c, b in zip(chosen, beta, strict=True)}
        if delta_bic > 2 and closure > 0:
            preds[target] = pred
            entries.append({"variable": target, "formula": formula(target, coef), "coefficients": coef,
                            "heldout_closure": float(closure), "support": _support(delta_bic),
                            "delta_bic": float(delta_bic)})  # fmt: skip
    entries.sort(key=lambda e: -e["heldout_closure"])
    after = _corrected(ho_r, log_ho, preds)
    total = 1.0 - gap(after) / gap0 if gap0 > 0 else 0.0
    eps = episode_gaps(ho_r.res)
    p_pred = paired_p(eps, episode_gaps(after))
    floor_eps = episode_gaps(floor)
    p_excess = paired_p(eps, floor_eps)  # one-sided: the physics episodes leave more than the floor
    excess = float(1.0 - floor_eps.sum() / eps.sum()) if eps.sum() > 0 else 0.0
    n_tr = int(np.isfinite(ho_r.res[:OBS]).sum())
    exceeds = p_excess < alpha / 2 and excess >= min_closure
    predictable = p_pred < alpha / 2 and total >= min_closure
    return {
        "discovered": entries,
        "remaining_gap": {
            "one_step_rms": float(np.sqrt(gap0 / max(n_tr, 1))),
            "floor": float(np.sqrt(gap(floor) / max(int(np.isfinite(floor[:OBS]).sum()), 1))),
            "p_value": min(1.0, 2.0 * min(p_excess, p_pred)),  # either test, Bonferroni over the two
            "excess_share": excess,
            "excess_p_value": p_excess,
            "predictable_share": float(total),
            "predictable_p_value": p_pred,
            "unpredictable_rms": float(np.sqrt(gap(after) / max(n_tr, 1))),
            "significant": bool(exceeds or predictable),
        },
    }


def _ols_noise_variance(x: np.ndarray, y: np.ndarray) -> float:
    """The residual variance of the full least-squares fit, as LassoLarsIC estimates it, from the normal
    equations: the columns are few and the rows many, where its own SVD-based solver is ten times slower."""
    beta, *_ = np.linalg.lstsq(x.T @ x, x.T @ y, rcond=None)
    r = y - x @ beta
    return float(r @ r) / (x.shape[0] - x.shape[1])


def _select(x: np.ndarray, y: np.ndarray, cols: list[int]) -> list[int]:
    """The library columns that BIC keeps (least-angle regression on unit-norm columns)."""
    if len(cols) == 1:
        return cols if abs(y.mean()) > 0 else []
    norm = np.linalg.norm(x, axis=0)
    keep = norm > 0
    xs = x[:, keep] / norm[keep]
    with warnings.catch_warnings():  # LARS stops early on exactly collinear terms (turn^2 of a still agent): harmless
        warnings.simplefilter("ignore", ConvergenceWarning)
        m = LassoLarsIC(criterion="bic", fit_intercept=False, noise_variance=_ols_noise_variance(xs, y)).fit(xs, y)
    idx = np.nonzero(keep)[0][np.nonzero(m.coef_)[0]]
    return [cols[i] for i in idx]
