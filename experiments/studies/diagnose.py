"""``anytime diagnose``: log physics episodes, then diagnose the gap to a kinematic model."""

from __future__ import annotations

import dataclasses
import io
import time
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import yaml
from matplotlib.figure import Figure

from ...agents.defaults import default_strategies, random_strategy
from ...agents.rules import Strategy
from ...monitor.config import DiagnosisConfig
from ...monitor.diagnosis import diagnose
from ...monitor.estimate import residuals, states
from ...monitor.fitting import model_with
from ...monitor.gap import OBS
from ...monitor.observation import ObservedLog, observe
from ...monitor.replay import EpisodeLog, open_loop
from ...monitor.verdict import Verdict
from ...world.params import ModelParams
from ...world.physics import PhysicsWorld
from ...world.residual_terms import Residual, from_coefficients
from ...world.rollout import rollout
from ...world.task import draw_noise
from ..config.scenario import Scenario
from ..config.schema import ConfigError, build, read_yaml, to_dict
from ..runtime.build import decision_maker
from ..runtime.files import require_memory, write_bytes_atomic, write_json_atomic, write_text_atomic
from ..runtime.recording import Recording, beside
from ..runtime.seeding import generator


def log_physics(
    scenario: Scenario, strategies: list[Strategy], episodes: int, seed: int, stream: tuple[int, ...] = ()
) -> EpisodeLog:
    """Play ``episodes`` physics episodes, strategies taking turns, and log everything; ``stream`` names
    further independent episodes of the same seed."""
    task = scenario.world.task
    noise = draw_noise(generator(seed, "diagnosis", *stream), episodes, task.steps)
    group = np.arange(episodes) % len(strategies)
    world = PhysicsWorld(scenario.world.physics)
    dm = decision_maker(scenario, strategies)
    policy = dm.policy(group, task.steps, generator(seed, "policy", 7, *stream) if dm.needs_rng else None)
    out = rollout(world, policy, task, scenario.world.target, noise, trace=True)
    return EpisodeLog.from_rollout(out, group, noise.u)


def load_model(path: str | None) -> ModelParams:
    if path is None:
        return ModelParams()
    return build(ModelParams, read_yaml(Path(path)), str(path))


def run_diagnosis(
    scenario: Scenario,
    model: ModelParams,
    episodes: int | None = None,
    seed: int = 0,
    candidates: tuple[str, ...] | None = None,
    extra: list[Strategy] | None = None,
    bootstrap: int | None = None,
) -> tuple[dict, EpisodeLog, list[Strategy]]:
    """Log physics episodes of the scenario and diagnose ``model`` against them; arguments left at
    None come from the scenario's ``diagnosis:`` section."""
    t0 = time.perf_counter()
    cfg = scenario.diagnosis
    cfg = dataclasses.replace(cfg, **{k: v for k, v in (("episodes", episodes), ("candidates", candidates),
                                                       ("bootstrap", bootstrap)) if v is not None})  # fmt: skip
    episodes = cfg.episodes
    require_diagnosis_memory(scenario, episodes, "a diagnosis")
    strategies = diagnosis_strategies(cfg, seed) + list(extra or [])
    if episodes < len(strategies):  # episodes go to the strategies in turn: the last would play none
        raise ConfigError(f"episodes: {episodes} for {len(strategies)} strategies (the diagnosis's "
                          f"{len(strategies) - len(extra or [])} and {len(extra or [])} given); allowed: at least one "
                          "episode per strategy (--episodes, diagnosis.episodes)")  # fmt: skip
    log = log_physics(scenario, strategies, episodes, seed)
    result, ho_set = diagnose_log(scenario, model, log, strategies, cfg, seed)
    result["wall_s"] = time.perf_counter() - t0
    return result, ho_set, strategies


def require_diagnosis_memory(scenario: Scenario, episodes: int, what: str) -> None:
    """A one-line refusal before a diagnosis of ``episodes`` episodes that this machine cannot hold."""
    require_memory(episodes * scenario.world.task.steps * 2 * 400.0, f"{what} of {episodes:,} episodes")  # traces, replays


def diagnosis_strategies(cfg: DiagnosisConfig, seed: int) -> list[Strategy]:
    """The strategies whose physics episodes a diagnosis logs: the defaults and ``cfg.random_strategies`` random ones."""
    rng = generator(seed, "strategies", 7)
    return default_strategies() + [random_strategy(rng, 24, name=f"random-{i}") for i in range(cfg.random_strategies)]


def diagnose_log(
    scenario: Scenario, model: ModelParams, log: EpisodeLog, strategies: list[Strategy], cfg: DiagnosisConfig, seed: int
) -> tuple[dict, EpisodeLog]:
    """The diagnosis of ``model`` against logged episodes: even episodes fit, odd ones are held out. Unless the
    diagnosis is ``privileged``, it sees the episodes only as a deployment would record them."""
    seen = log if cfg.privileged else as_recorded(scenario, log, seed)
    idx = np.arange(seen.n)
    fit_set, ho_set = seen.subset(idx[idx % 2 == 0]), seen.subset(idx[idx % 2 == 1])
    result = diagnose(fit_set, ho_set, strategies, scenario.world.task, scenario.world.target, model, cfg,
                      generator(seed, "diagnosis", 1), scenario.learning.decision)  # fmt: skip
    result["episodes"] = {"total": int(log.n), "fit": int(fit_set.n), "heldout": int(ho_set.n)}
    if not cfg.privileged:
        result["observation"] = to_dict(scenario.monitor.observation)
    result["strategies"] = [s.name for s in strategies]
    return result, ho_set


def as_recorded(scenario: Scenario, log: EpisodeLog, seed: int, stream: tuple[int, ...] = ()) -> ObservedLog:
    """The logged episodes through the scenario's pose tracker (``monitor.observation``)."""
    return observe(log, scenario.monitor.observation, generator(seed, "observation", *stream))


def write_outputs(out: Path, result: dict, log: EpisodeLog, scenario: Scenario, model: ModelParams) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "diagnosis.json", result)
    final, note = final_model(result, model), ""
    if residual_widens(result["verdict"]):  # a learner would meet a worse model with it than without
        final = dataclasses.replace(final, residual=Residual())
        note = "# the discovered residual is left out: it widens the held-out task gap (diagnosis.json has it)\n"
    write_text_atomic(out / "model.yaml", "# the diagnosed model: pass it back with --model\n" + note
                      + yaml.safe_dump(to_dict(final), sort_keys=False))  # fmt: skip
    write_text_atomic(out / "report.md", report(result))
    shown = _drawable(log)
    plots(out, result, shown, model)
    record(out / "diagnosis.rrd", result, shown, model)


def _drawable(log: EpisodeLog | ObservedLog) -> EpisodeLog | ObservedLog:
    """The episodes a picture can start from: with a deployment's log, those whose first three poses of both agents
    were measured (the model's estimate of the state at the second needs its neighbours)."""
    if not isinstance(log, ObservedLog):
        return log
    ok = log.seen[:3].all(axis=(0, 1))
    return log.subset(np.nonzero(ok)[0]) if ok.any() else log


def _positions(log: EpisodeLog | ObservedLog) -> np.ndarray:
    """(T+1, 2, N, 2) where the agents were: the simulator's positions, or the measured poses with their gaps
    drawn straight."""
    if not isinstance(log, ObservedLog):
        return log.pos
    p = log.pose[..., :2].copy()
    t = np.arange(p.shape[0])
    for a in range(2):
        for i in range(p.shape[2]):
            ok = log.seen[:, a, i]
            for c in range(2):
                p[:, a, i, c] = np.interp(t, t[ok], p[ok, a, i, c]) if ok.any() else np.nan
    return p


def _ci(r: dict, which: str, value: bool = False) -> str:
    """A deployment's task gap has an interval (fresh model episodes against the logged ones)."""
    ci = r.get("task", {}).get(which, {}).get("ci")
    if ci is None:
        return ""
    return f" [{ci[0]:.3f}, {ci[1]:.3f}]" if value else " (95% interval)"


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def verdict_line(v: Verdict) -> str:
    """The verdict in one sentence (the command's output, the report's first line)."""
    rg = v.remaining_gap
    rest = (f"what remains (one-step RMS {rg.one_step_rms:.2f} against a floor of {rg.floor:.2f}) "
            + ("is not noise" if rg.significant else "is noise"))  # fmt: skip
    pw = v.power
    if not v.decidable:
        head = "a significant gap, but too few episodes to identify it" if rg.significant else "too few episodes to decide"
        return (f"{head}: {pw.heldout_episodes} held-out episodes give no p-value below "
                f"{pw.smallest_p:.3g}; testing {pw.candidates} candidates at alpha {pw.alpha:g} needs "
                f"{pw.heldout_needed} (--episodes {pw.episodes_needed} or more); one-step RMS "
                f"{rg.one_step_rms:.2f} against a floor of {rg.floor:.2f}")  # fmt: skip
    if v.explained:
        return f"explained by {', '.join(v.effects) or 'dropping ' + ', '.join(v.dropped)}; {rest}"
    if v.effects and v.closure > 0:
        return f"{', '.join(v.effects)} close part of the gap, but {rest}: unexplained"
    if v.effects:
        return f"unexplained: {', '.join(v.effects)} close nothing on the held-out episodes; {rest}"
    return (
        f"unexplained: no candidate closes a material share; {rest}"
        if v.significant_gap
        else f"no significant gap: the model agrees with the logged episodes; {rest}"
    )


def data_line(r: dict) -> str:
    """What the diagnosis saw: a deployment's record, or the simulator's whole log."""
    if r.get("mode") != "observable":
        return ("privileged mode: the simulator's whole log (true states of both agents, the target's commands, the "
                "episodes' random draws)")  # fmt: skip
    o = r.get("observation", {})
    return (f"observable mode: what a deployment records. Poses of both agents from an external tracker (position sd "
            f"{o.get('position_sd', '?')}, heading sd {o.get('heading_sd_deg', '?')} deg, one every "
            f"{o.get('pose_every', '?')} steps, {o.get('dropout', 0):.0%} missing); the tracker's own commands, range "
            f"readings and payoffs. States are the model's estimates; the floor and the task gap come from fresh model "
            f"episodes (a parametric bootstrap)")  # fmt: skip


def report(r: dict) -> str:
    v = r["verdict"]
    rg = v.remaining_gap
    lines = ["# Sim-to-real gap diagnosis", "", f"**Verdict:** {verdict_line(v)}.", "", f"**Data:** {data_line(r)}.", ""]
    if v.params:
        lines += ["| effect | fitted | 95% interval |", "| --- | --- | --- |"]
        for nm, val in v.params.items():
            lines.append(f"| {nm} | {val} | {v.intervals.get(nm, '-')} |")
        lines.append("")
    if v.unidentifiable:
        lines += [f"Not identifiable from these episodes (interval wider than the allowed range): "
                  f"{', '.join(v.unidentifiable)}.", ""]  # fmt: skip
    lines += ["## What remains (held-out episodes)", "", "| test | value | p |", "| --- | --- | --- |",
              f"| one-step RMS after the chosen effects | {rg.one_step_rms:.3f} | |",
              f"| floor: the same model against data it simulated itself (same episodes, same draws) | {rg.floor:.3f} | |",
              f"| share of the remaining gap above the floor | {rg.excess_share:.1%} | {rg.excess_p_value:.2g} |",
              f"| share the library of state terms predicts | {rg.predictable_share:.1%} | {rg.predictable_p_value:.2g} |",
              "", f"Significant (either share >= the material share, at the level): **{rg.significant}**.", ""]  # fmt: skip
    if v.discovered:
        lines += ["## Beyond the catalogue: discovered terms", "",
                  "| variable | formula | held-out closure | support (ΔBIC) |", "| --- | --- | --- | --- |"]  # fmt: skip
        for d in v.discovered:
            lines.append(f"| {d['variable']} | `{d['formula']}` | {d['heldout_closure']:.1%} | {d['support']} "
                         f"({d['delta_bic']:.0f}) |")  # fmt: skip
        lines.append("")
    if v.residual:
        lines += [f"**As the model's residual** (`residual:` in `model.yaml`, its coefficients refitted through the model's "
                  f"step): one-step RMS {v.one_step_rms_after:.2f} -> {v.one_step_rms_residual:.2f}, closing "
                  f"{v.residual_closure:.0%} of what lay above the floor; task gap {v.task_gap_after:.3f} -> "
                  f"{v.task_gap_residual:.3f}.", ""]  # fmt: skip
    for d in r["inseparable"]:
        sep = d["separated_by"]
        lines += [f"**Inseparable:** {d['pair'][0]} and {d['pair'][1]} close the gap equally well on these episodes "
                  f"(held-out gaps {d['heldout_gap'][0]:.4g} and {d['heldout_gap'][1]:.4g}; their difference lies in "
                  f"[{d['difference_ci'][0]:.3g}, {d['difference_ci'][1]:.3g}], p = {d['p_value']:.2g}). Episodes in which "
                  f"{sep['variable']} is {sep['situation']} (strategy {sep['strategy']}) would separate them.", ""]  # fmt: skip
    lines += ["## How far it shrinks (held-out episodes)", "", "| measure | before | after |", "| --- | --- | --- |",
              f"| one-step RMS residual (distance) | {v.one_step_rms_before:.2f} | {v.one_step_rms_after:.2f} |",
              f"| {r.get('k', 5)}-step divergence (distance) | {v.kstep_before:.1f} | {v.kstep_after:.1f} |",
              f"| task-level payoff gap{_ci(r, 'before')} | {v.task_gap_before:.3f} | {v.task_gap_after:.3f}"
              f"{_ci(r, 'after', True)} |",
              f"| rank correlation of strategies | {_fmt(v.rank_correlation_before, '.2f')} | "
              f"{_fmt(v.rank_correlation_after, '.2f')} |", "",
              "## Forward selection (best candidate of each round)", "",
              "| round | candidate | params | closure of what is above the floor | LR p | paired p | Holm p | accepted |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for i, c in enumerate(r["selection"], 1):
        lines.append(f"| {i} | {c['name']} | {c['params'][c['name']]} | {c['step_closure']:.1%} | {c['lr_p_value']:.2g} | "
                     f"{c['paired_p_value']:.2g} | {c['holm_p_value']:.2g} | {c['accepted']} |")  # fmt: skip
    lines += ["", "## Candidates of the first round, best first", "",
              "| candidate | params | held-out gap | closure |", "| --- | --- | --- | --- |"]  # fmt: skip
    for c in r["candidates"]:
        lines.append(f"| {c['name']} | {c['params'][c['name']]} | {c['heldout_gap']:.4g} | {c['closure']:.1%} |")
    lines += ["", "## Where the gap lies (before)", "", "| variable | situation | share | 95% CI |", "| --- | --- | --- | --- |"]
    for w in r["where"][:15]:
        ci = w.get("ci", [float("nan")] * 2)
        lines.append(f"| {w['variable']} | {w['situation']} | {w['share']:.1%} | [{ci[0]:.1%}, {ci[1]:.1%}] |")
    lines += ["", "Share by variable: " + ", ".join(f"{k} {x:.1%}" for k, x in r["where_by_variable"].items()), ""]
    return "\n".join(lines) + "\n"


def plots(out: Path, r: dict, log: EpisodeLog, model: ModelParams) -> None:
    def save(fig: Figure, name: str) -> None:
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, format="png")
        write_bytes_atomic(out / name, buf.getvalue())

    fig = Figure(figsize=(9, 4.5), dpi=110)
    ax = fig.subplots()
    top = r["where"][:15]
    labels = [f"{w['variable']} | {w['situation']}" for w in top][::-1]
    ax.barh(labels, [w["share"] for w in top][::-1], xerr=np.array([[w["share"] - w["ci"][0], w["ci"][1] - w["share"]]
            for w in top][::-1]).T if top and "ci" in top[0] else None, color="tab:orange")  # fmt: skip
    ax.set_xlabel("share of the one-step gap (held-out)")
    ax.set_title("Where the gap lies: residuals by variable and situation")
    save(fig, "residuals_by_situation.png")
    fig = Figure(figsize=(7, 3.5), dpi=110)
    ax = fig.subplots()
    cands = r["candidates"]
    ax.bar([c["name"] for c in cands], [c["closure"] for c in cands], color="tab:green")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("held-out closure")
    ax.set_title("Candidate effects, best first")
    ax.tick_params(axis="x", rotation=30)
    save(fig, "candidate_ranking.png")
    fig = Figure(figsize=(12, 4), dpi=110)
    axes = fig.subplots(1, 3)
    before, after = _open_loop(log, model), _open_loop(log, final_model(r, model))
    seen = _positions(log)
    for k, ax in enumerate(axes):
        for agent, c in ((0, "tab:blue"), (1, "tab:red")):
            ax.plot(*seen[:, agent, k].T, color=c, lw=2, label="physics" if agent == 0 else None)
            ax.plot(*before[:, agent, k].T, color=c, ls=":", label="model before" if agent == 0 else None)
            ax.plot(*after[:, agent, k].T, color=c, ls="--", label="model after" if agent == 0 else None)
        ax.set_aspect("equal")
        ax.set_title(f"held-out episode {k}")
    axes[0].legend(fontsize=7)
    save(fig, "overlay_before_after.png")


def residual_widens(v: Verdict) -> bool:
    """Whether the discovered residual leaves a wider task gap on the held-out episodes than the catalogue's model."""
    return bool(v.residual) and v.task_gap_residual > v.task_gap_after


def final_model(r: dict, model: ModelParams) -> ModelParams:
    """The diagnosed model: ``model``'s settings with the verdict's extensions and, where the catalogue leaves a gap
    the discovery predicts, its terms as the residual extension."""
    m = model_with(model, {nm: np.array(v, float) for nm, v in r["verdict"].model_params.items()})
    return dataclasses.replace(m, residual=from_coefficients(r["verdict"].residual))


def _open_loop(log: EpisodeLog | ObservedLog, model: ModelParams) -> np.ndarray:
    """Whole episodes in the model from the initial state (the true one, or the model's estimate from a deployment's
    poses) with the logged actions: (T+1, 2, N, 2). A deployment's log has no target commands: its target is NaN, and
    its tracker's state is first estimated at the second pose, so its path starts there (and at the first pose)."""
    if not isinstance(log, ObservedLog):
        return open_loop(log, model, np.array([0]), log.steps)
    out = np.full((log.steps + 1, 2, log.n, 2), np.nan)
    out[1:] = open_loop(states(log, model), model, np.array([1]), log.steps - 1)
    out[0, 0] = log.pose[0, 0, :, :2]
    return out


def record(path: Path, r: dict, log: EpisodeLog, model: ModelParams, episodes: int = 10) -> None:
    """Physics and model trajectories of the same episodes overlaid (open loop from the same start, the
    logged commands), the one-step error of the plain and the diagnosed model per step (motion in
    distance units; the range reading apart, its scale is the sensor's noise) and the verdict."""
    with Recording(path, "anytime-diagnose", _blueprint()) as rec:
        final = final_model(r, model)
        n = min(episodes, log.n)
        _record_overlay(rec.rec, log, model, final, n)
        _record_errors(rec.rec, log, model, final, n)
        _record_verdict(rec.rec, r["verdict"])


def _blueprint() -> rrb.Blueprint:
    """The recording's layout: the overlaid paths beside the one-step errors and the verdict."""
    panels = [
        rrb.TimeSeriesView(origin="error/motion", name="one-step motion error per step (distance)"),
        rrb.TimeSeriesView(origin="error/range", name="one-step range-reading error per step (distance)"),
        rrb.TextLogView(origin="verdict", name="verdict"),
    ]
    return beside(
        rrb.Spatial2DView(origin="overlay", name="physics (black) vs model before (red) and after (green)"), panels, [3, 2]
    )


def _record_overlay(rec: rr.RecordingStream, log: EpisodeLog, model: ModelParams, final: ModelParams, n: int) -> None:
    """The first ``n`` episodes' paths in physics and, open loop, in the model before and after, drawn step by step."""
    paths = {"physics": _positions(log), "model_before": _open_loop(log, model), "model_after": _open_loop(log, final)}
    colors = {"physics": (30, 30, 30), "model_before": (220, 60, 60), "model_after": (40, 160, 80)}
    t1 = log.steps + 1
    for e in range(n):
        idx = [
            rr.TimeColumn("step", sequence=e * t1 + np.arange(t1)),
            rr.TimeColumn("episode", sequence=np.full(t1, e)),
        ]
        for name, p in paths.items():
            for agent, who in ((0, "tracker"), (1, "target")):
                q = p[:, agent, e]
                if not np.isfinite(q).all():  # the target of a deployment's log: the model cannot play it
                    continue
                rec.send_columns(f"overlay/{name}/{who}", indexes=idx, columns=rr.LineStrips2D.columns(
                    strips=[q[: j + 1] for j in range(t1)], colors=[colors[name]] * t1))  # fmt: skip


def _record_errors(rec: rr.RecordingStream, log: EpisodeLog, model: ModelParams, final: ModelParams, n: int) -> None:
    """The one-step errors of the plain and the diagnosed model per step of the first ``n`` episodes: motion, range reading."""
    t1 = log.steps + 1
    steps = (np.arange(n)[:, None] * t1 + np.arange(log.steps)[None, :]).ravel()  # (episode, step) in order
    for label, m, color in (("before", model, (220, 60, 60)), ("after", final, (40, 160, 80))):
        res = residuals(log, m)[:, :, :n]  # (variables, T, n)
        sq = res[:OBS] ** 2  # a deployment's log leaves steps with no motion row (before its states are estimated)
        counted = np.isfinite(sq).sum(axis=0)
        motion = np.where(counted > 0, np.sqrt(np.nansum(sq, axis=0) / np.maximum(counted, 1)), np.nan).T.ravel()
        reading = np.abs(res[OBS]).T.ravel()
        for kind, values in (("motion", motion), ("range", reading)):
            ok = np.isfinite(values)
            entity = f"error/{kind}/{label}"
            rec.log(entity, rr.SeriesLines(names=f"{label} ({'plain' if label == 'before' else 'diagnosed'} model)",
                                           colors=[color]), static=True)  # fmt: skip
            if ok.any():
                rec.send_columns(entity, indexes=[rr.TimeColumn("step", sequence=steps[ok])],
                                 columns=rr.Scalars.columns(scalars=values[ok]))  # fmt: skip


def _record_verdict(rec: rr.RecordingStream, v: Verdict) -> None:
    """The verdict in a few lines of text, at the first step."""
    rec.set_time("step", sequence=0)
    rg = v.remaining_gap
    for line in (
        f"effects: {', '.join(v.effects) or 'none'}; explained: {v.explained}; held-out closure {v.closure:.2f}",
        f"one-step RMS {v.one_step_rms_before:.2f} -> {v.one_step_rms_after:.2f} "
        f"(floor {rg.floor:.2f}); "
        f"task gap {v.task_gap_before:.3f} -> {v.task_gap_after:.3f}",
        *(f"{k}: {val}" for k, val in v.params.items()),
        *(f"discovered: {d['formula']} (closure {d['heldout_closure']:.2f})" for d in v.discovered),
        *(
            [
                f"as a residual: one-step RMS {v.one_step_rms_residual:.2f}, closing {v.residual_closure:.2f} of what "
                f"lay above the floor"
            ]
            if v.residual
            else []
        ),
    ):
        rec.log("verdict", rr.TextLog(line))
