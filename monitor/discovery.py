"""Beyond the catalogue: what the remaining one-step residual still says about the world.

Per variable, a formula of at most three terms for what the model misses (the negated residual), from a
small library in the frame where each effect lives (``LIBRARY``), chosen by forward selection with BIC
over episodes, refitted by least squares and scored on held-out episodes. A current the catalogue was
not allowed to name comes back as constant world-frame position corrections ``tracker.dx``,
``tracker.dy``; drag as a loss in proportion to the velocity; slip as sideways velocity kept; a delay
as the command of the step before; a sensor bias as a constant on the range reading. The same held-out
scoring is the test of the remaining gap: a residual that no term predicts on held-out episodes is noise
(the model's floor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.effects import delay_steps
from ..world.model import ModelParams
from ..world.task import wrap_angle
from .gap import OBS, episode_gaps, gap, paired_p
from .replay import AGENTS, EpisodeLog, applied_commands, one_step, residuals

TRACE = 0.005  # a formula that closes less of the whole held-out gap than this is not reported
MAX_TERMS = 3  # per variable: a formula a person can read and check against a mechanism
# Each variable's library, in the frame where the effects it would show live. Position misses are in the world
# frame (a current is a constant there); "vel" is the axis's ground velocity (drag: a loss in proportion, and
# "vel|v|" for a drag that grows with speed), "lat" the sideways velocity's share of the axis (slip: sideways
# velocity kept), "cmd" and "cmd_prev" the commanded velocity on the axis now and a step before (a delay).
# Heading misses are in distance units (heading x speed): the commanded turn now and a step before, at speed.
# Speed misses: speed, its square, the commanded speed now and a step before.
LIBRARY = {
    "dx": ("1", "vel", "vel|v|", "lat", "cmd", "cmd_prev"),
    "dy": ("1", "vel", "vel|v|", "lat", "cmd", "cmd_prev"),
    "heading": ("1", "v", "v·turn", "v·turn_prev", "v·turn|turn|"),
    "speed": ("1", "v", "v|v|", "v_cmd", "v_cmd_prev"),
    "range_reading": ("1",),
}
TARGETS = tuple(f"{a}.{v}" for a in AGENTS for v in ("dx", "dy", "heading", "speed")) + ("tracker.range_reading",)
TERMS = tuple(dict.fromkeys(t for terms in LIBRARY.values() for t in terms))


@dataclass(frozen=True)
class Residuals:
    """What the model misses on one set of episodes, per target (T, N), and the library of each kind of target."""

    miss: dict[str, np.ndarray]
    library: dict[str, np.ndarray]
    res: np.ndarray  # the (variables, T, N) residuals, for the gap


def library(log: EpisodeLog, model: ModelParams) -> dict[str, np.ndarray]:
    """Per kind of variable (``LIBRARY``'s keys), its terms' columns (T, 2, N, terms)."""
    h_cmd, s_cmd = applied_commands(log, delay_steps(model.extensions))
    h = log.heading[:-1]
    vx, vy = log.vel[:-1, ..., 0], log.vel[:-1, ..., 1]
    v = np.hypot(vx, vy)
    c, s = np.cos(h), np.sin(h)
    lat = -vx * s + vy * c
    turn = wrap_angle(h_cmd - h)
    # the command of the step before, as the policy gave it (the tracker's) or the task did (the target's)
    asked_turn = wrap_angle(log.cmd_heading - h)
    asked_turn[:, 0] = log.act_turn
    asked_speed = log.cmd_speed.copy()
    asked_speed[:, 0] = log.act_speed
    turn_prev, v_cmd_prev = np.zeros_like(h), v.copy()
    turn_prev[1:], v_cmd_prev[1:] = asked_turn[:-1], asked_speed[:-1]
    h_prev = h + turn_prev
    one = np.ones_like(h)
    axis = lambda vel, lat_share, cmd, cmd_prev: np.stack([one, vel, vel * v, lat * lat_share, cmd, cmd_prev], axis=-1)
    return {
        "dx": axis(vx, -s, s_cmd * np.cos(h_cmd), v_cmd_prev * np.cos(h_prev)),
        "dy": axis(vy, c, s_cmd * np.sin(h_cmd), v_cmd_prev * np.sin(h_prev)),
        "heading": np.stack([one, v, v * turn, v * turn_prev, v * turn * np.abs(turn)], axis=-1),
        "speed": np.stack([one, v, v * v, s_cmd, v_cmd_prev], axis=-1),
        "range_reading": one[..., None],
    }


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


def _support(delta_bic: float, closure: float, own: float, material: float) -> str:
    """Kass and Raftery's bands for a difference in BIC; "strong" also needs a material held-out closure: of the
    variable's own miss (``material``, the diagnosis's min_closure) and of the whole gap (a quarter of that). A
    formula that BIC likes on many steps of a variable the gap hardly has is no finding."""
    if delta_bic > 10 and own >= material and closure >= material / 4:
        return "strong"
    return "weak" if delta_bic > 2 else "none"


def _term_name(t: str) -> str:
    return {"1": ""}.get(t, t)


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
        kind = target.split(".")[1]
        yf, yh = fit_r.miss[target], ho_r.miss[target]
        xf, xh = fit_r.library[kind][:, agent_of[target]], ho_r.library[kind][:, agent_of[target]]
        okf, okh = np.isfinite(yf), np.isfinite(yh)
        if okf.sum() < 2 * xf.shape[-1] or okh.sum() < 2:
            continue
        chosen = _select(xf[okf], yf[okf], yf.shape[1])
        if not chosen:
            continue
        beta, *_ = np.linalg.lstsq(xf[okf][:, chosen], yf[okf], rcond=None)
        pred = np.where(okh, xh[:, :, chosen] @ beta, 0.0)
        sse0 = float(np.sum(yh[okh] ** 2))
        sse1 = float(np.sum((yh[okh] - pred[okh]) ** 2))
        n = yh.shape[1]  # BIC counts episodes: the steps of one episode are not independent
        delta_bic = n * np.log(max(sse0, 1e-300) / max(sse1, 1e-300)) - len(chosen) * np.log(n)
        closure = 1.0 - gap(_corrected(ho_r, log_ho, {target: pred})) / gap0 if gap0 > 0 else 0.0
        own = 1.0 - sse1 / sse0 if sse0 > 0 else 0.0  # of this variable's own held-out miss
        coef = {LIBRARY[kind][c]: float(b) for c, b in zip(chosen, beta, strict=True)}
        if delta_bic > 2 and closure >= TRACE:
            preds[target] = pred
            entries.append({"variable": target, "formula": formula(target, coef), "coefficients": coef,
                            "heldout_closure": float(closure), "variable_closure": float(own),
                            "support": _support(delta_bic, closure, own, min_closure),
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
