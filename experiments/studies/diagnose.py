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
from ...monitor.diagnosis import diagnose, with_effects
from ...monitor.replay import EpisodeLog, open_loop
from ...world.model import ModelParams
from ...world.physics import PhysicsWorld
from ...world.rollout import rollout
from ...world.task import draw_noise
from ..config.scenario import Scenario
from ..config.schema import build, read_yaml, to_dict
from ..runtime.build import decision_maker
from ..runtime.files import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..runtime.recording import Recording
from ..runtime.seeding import generator


def log_physics(scenario: Scenario, strategies: list[Strategy], episodes: int, seed: int) -> EpisodeLog:
    """Play ``episodes`` physics episodes, strategies taking turns, and log everything."""
    task = scenario.world.task
    noise = draw_noise(generator(seed, "diagnosis"), episodes, task.steps)
    group = np.arange(episodes) % len(strategies)
    world = PhysicsWorld(scenario.world.physics)
    dm = decision_maker(scenario, strategies)
    policy = dm.policy(group, task.steps, generator(seed, "policy", 7) if dm.needs_rng else None)
    out = rollout(world, policy, task, scenario.world.target, noise, trace=True)
    a = out.trace.arrays()
    return EpisodeLog(
        pos=a["pos"], heading=a["heading"], vel=a["vel"], act_turn=a["act_turn"], act_speed=a["act_speed"],
        cmd_heading=a["cmd_heading"], cmd_speed=a["cmd_speed"], detected=a["detected"], read_range=a["read_range"],
        payoff=out.payoff, strategy=group, noise_u=noise.u,
    )  # fmt: skip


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
    rng = generator(seed, "strategies", 7)
    strategies = default_strategies() + [random_strategy(rng, 24, name=f"random-{i}") for i in range(cfg.random_strategies)]
    strategies += list(extra or [])
    log = log_physics(scenario, strategies, episodes, seed)
    idx = np.arange(episodes)
    fit_set, ho_set = log.subset(idx[idx % 2 == 0]), log.subset(idx[idx % 2 == 1])
    result = diagnose(fit_set, ho_set, strategies, scenario.world.task, scenario.world.target, model, cfg,
                      generator(seed, "diagnosis", 1), scenario.learning.decision)  # fmt: skip
    result["episodes"] = {"total": episodes, "fit": int(fit_set.n), "heldout": int(ho_set.n)}
    result["strategies"] = [s.name for s in strategies]
    result["wall_s"] = time.perf_counter() - t0
    return result, ho_set, strategies


def write_outputs(out: Path, result: dict, log: EpisodeLog, scenario: Scenario, model: ModelParams) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "diagnosis.json", result)
    final = with_effects(model, _final_values(result, model))
    write_text_atomic(out / "model.yaml", "# the diagnosed model: pass it back with --model\n"
                      + yaml.safe_dump(to_dict(final), sort_keys=False))  # fmt: skip
    write_text_atomic(out / "report.md", report(result))
    plots(out, result, log, model)
    record(out / "diagnosis.rrd", result, log, model)


def report(r: dict) -> str:
    v = r["verdict"]
    lines = ["# Sim-to-real gap diagnosis", ""]
    if v["explained"]:
        lines.append(f"**Verdict:** the gap is explained by {', '.join(v['effects'])} "
                     f"(held-out closure {v['closure']:.0%}).")  # fmt: skip
    elif v["significant_gap"]:
        top = r["where"][0]
        lines.append(f"**Verdict:** no candidate explains the gap; it lies mostly in {top['variable']} "
                     f"({top['situation']}, {top['share']:.0%} of the total).")  # fmt: skip
    else:
        lines.append("**Verdict:** no significant gap remains between the model and the physics world.")
    lines += ["", "## How far it shrinks (held-out episodes)", "", "| measure | before | after |", "| --- | --- | --- |",
              f"| one-step RMS residual (distance) | {v['one_step_rms_before']:.2f} | {v['one_step_rms_after']:.2f} |",
              f"| {r.get('k', 5)}-step divergence (distance) | {v['kstep_before']:.1f} | {v['kstep_after']:.1f} |",
              f"| task-level payoff gap | {v['task_gap_before']:.3f} | {v['task_gap_after']:.3f} |",
              f"| rank correlation of strategies | {v['rank_correlation_before']:.2f} | "
              f"{v['rank_correlation_after']:.2f} |", "",
              "## Which effect: candidates (first round, best first)", "",
              "| candidate | params | held-out gap | closure | LR p | BIC |", "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for c in r["candidates"]:
        lines.append(f"| {c['name']} | {c['params'][c['name']]} | {c['heldout_gap']:.4g} | {c['closure']:.1%} | "
                     f"{c['lr_p_value']:.2g} | {c['criterion']:.5g} |")  # fmt: skip
    lines += [
        "",
        "## Where the gap lies (before)",
        "",
        "| variable | situation | share | 95% CI |",
        "| --- | --- | --- | --- |",
    ]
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
    before, after = _open_loop(log, model), _open_loop(log, with_effects(model, _final_values(r, model)))
    for k, ax in enumerate(axes):
        for agent, c in ((0, "tab:blue"), (1, "tab:red")):
            ax.plot(*log.pos[:, agent, k].T, color=c, lw=2, label="physics" if agent == 0 else None)
            ax.plot(*before[:, agent, k].T, color=c, ls=":", label="model before" if agent == 0 else None)
            ax.plot(*after[:, agent, k].T, color=c, ls="--", label="model after" if agent == 0 else None)
        ax.set_aspect("equal")
        ax.set_title(f"held-out episode {k}")
    axes[0].legend(fontsize=7)
    save(fig, "overlay_before_after.png")


def _final_values(r: dict, model: ModelParams) -> dict:
    return {nm: np.array(v, float) for nm, v in r["verdict"]["params"].items()}


def _open_loop(log: EpisodeLog, model: ModelParams) -> np.ndarray:
    """Whole episodes in the model from the true initial state with the logged actions: (T+1, 2, N, 2)."""
    return open_loop(log, model, np.array([0]), log.steps)


def record(path: Path, r: dict, log: EpisodeLog, model: ModelParams, episodes: int = 10) -> None:
    bp = rrb.Blueprint(rrb.Horizontal(rrb.Spatial2DView(origin="overlay", name="physics vs model (same episodes)"),
                                      rrb.TextLogView(origin="verdict")))  # fmt: skip
    rec = Recording(path, "anytime-diagnose", bp)
    paths = {"physics": log.pos, "model_before": _open_loop(log, model),
             "model_after": _open_loop(log, with_effects(model, _final_values(r, model)))}  # fmt: skip
    colors = {"physics": (30, 30, 30), "model_before": (220, 60, 60), "model_after": (40, 160, 80)}
    t1 = log.steps + 1
    for e in range(min(episodes, log.n)):
        idx = [
            rr.TimeColumn("step", sequence=e * t1 + np.arange(t1)),
            rr.TimeColumn("episode", sequence=np.full(t1, e)),
        ]
        for name, p in paths.items():
            for agent, who in ((0, "tracker"), (1, "target")):
                q = p[:, agent, e]
                rec.rec.send_columns(f"overlay/{name}/{who}", indexes=idx, columns=rr.LineStrips2D.columns(
                    strips=[q[: j + 1] for j in range(t1)], colors=[colors[name]] * t1))  # fmt: skip
    v = r["verdict"]
    rec.rec.log("verdict", rr.TextLog(f"effects {v['effects']}, explained {v['explained']}, closure {v['closure']:.2f}"),
                static=True)  # fmt: skip
    rec.close()
