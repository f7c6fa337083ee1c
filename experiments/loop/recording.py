"""The recording of one anytime run. Every view holds quantities of one scale, and every view has
data on the timeline the recording opens with (``executed_episode``): the physics episodes, the
payoff with the adoptions marked, the strategy in use, the target's speed as the monitor sees it
against the model and the world, the monitor's p-values against alpha with the restarts marked,
each fitted model effect against the physics setting, the learner's scores, and the block scores."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..config.scenario import Scenario
from ..runtime.recording import Recording, log_curves, log_obstacles, log_world
from .execution import RunLog

BLUE, RED, GREEN, GREY, ORANGE, PURPLE = (
    (40, 140, 255),
    (230, 70, 50),
    (40, 170, 90),
    (140, 140, 140),
    (250, 160, 20),
    (150, 80, 200),
)


def run_blueprint(effects: list[str], statistic: bool) -> rrb.Blueprint:
    monitor = (rrb.TimeSeriesView(origin="monitor/glr", name="detector: log-likelihood ratio and threshold (restarts marked)")
               if statistic else
               rrb.TimeSeriesView(origin="monitor/p", name="monitor: p-values and alpha (restarts marked)",
                                  axis_y=rrb.ScalarAxis(range=(0.0, 1.0))))  # fmt: skip
    effect_views = [rrb.TimeSeriesView(origin=f"effects/{e}", name=f"{e}: fitted (model) vs physics") for e in effects]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="world", name="physics episodes (tracker blue, target red)"),
                rrb.TextLogView(origin="events", name="events: restarts, model fits, disagreements, adoptions"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                _score_view("execution/payoff", "payoff per executed episode (adoptions marked)"),
                rrb.TimeSeriesView(origin="execution/strategy", name="strategy in use (id)"),
                rrb.TimeSeriesView(origin="monitor/speed", name="target speed: samples, model, world"),
                rrb.TimeSeriesView(origin="monitor/spread", name="target speed sd: model, world"),
                monitor,
            ),
            rrb.Vertical(
                *effect_views,
                _score_view("learning/score", "learner: best, mean, hypothesis (model)"),
                _score_view("blocks", "block score (1000 physics episodes)"),
            ),
            column_shares=[2, 2, 2],
        ),
        collapse_panels=True,
    )


def _score_view(origin: str, name: str) -> rrb.TimeSeriesView:
    """A view of payoffs or scores: one fixed range, 0 to just above 1, so views of a run compare at a glance."""
    return rrb.TimeSeriesView(origin=origin, name=name, axis_y=rrb.ScalarAxis(range=(0.0, 1.05)))


def record_run(path: Path, scenario: Scenario, result: dict, log: RunLog, history: list[dict]) -> None:
    """One recording per run of the anytime study; every series goes in as columns."""
    effects = sorted({k for d in log.model_effects + log.physics_effects for k in d})
    statistic = bool(np.isfinite(log.statistic).any()) if log.statistic else False
    with Recording(path, "anytime-run", run_blueprint(effects, statistic)) as r:
        rec = r.rec
        task = scenario.world.task
        if log.traces:
            ks = np.array([k for k, _ in log.traces])
            pos = np.stack([p for _, p in log.traces])  # (E, T+1, agent, xy)
            starts = (ks - 1) * pos.shape[1]
            log_world(rec, pos, ks, starts, "executed_episode", task.detection_radius, task.tracking_distance)
            log_obstacles(rec, scenario.world.physics.obstacles)
        n = len(log.payoff)
        episodes = np.arange(1, n + 1)

        def style(entity: str, name: str, color: tuple, points: bool = False) -> None:
            kind = rr.SeriesPoints(names=name, colors=[color], markers="circle", marker_sizes=3.0) if points else \
                rr.SeriesLines(names=name, colors=[color], widths=1.5)  # fmt: skip
            rec.log(entity, kind, static=True)

        def series(entity: str, values, at=episodes) -> None:
            if len(at):
                rec.send_columns(entity, indexes=[rr.TimeColumn("executed_episode", sequence=np.asarray(at))],
                                 columns=rr.Scalars.columns(scalars=np.asarray(values, float)))  # fmt: skip

        _execution_series(log, style, series)
        _speed_series(log, episodes, style, series)
        _monitor_series(scenario, log, statistic, style, series)
        _effect_series(rec, log, effects, style, series)
        _events(rec, log)
        _learning_series(rec, log, history, style, series)
        _block_series(rec, scenario, result, style)


def _execution_series(log: RunLog, style: Callable[..., None], series: Callable[..., None]) -> None:
    """The payoff per executed episode with the adoptions marked, and the id of the strategy in use."""
    payoff = np.asarray(log.payoff)
    style("execution/payoff/payoff", "payoff", BLUE)
    series("execution/payoff/payoff", payoff)
    style("execution/payoff/adoption", "adoption", GREEN, points=True)
    adopted = [a.episode for a in log.adoptions]
    series("execution/payoff/adoption", np.full(len(adopted), 1.02), adopted)
    style("execution/strategy/id", "strategy id", GREY)
    series("execution/strategy/id", log.strategy_id)


def _speed_series(log: RunLog, episodes: np.ndarray, style: Callable[..., None], series: Callable[..., None]) -> None:
    """The target's speed as the monitor samples it, against the model's and the world's mean and sd."""
    env, model = np.asarray(log.env), np.asarray(log.model)
    counts = [len(s) for s in log.samples]
    style("monitor/speed/samples", "speed samples", GREY, points=True)
    flat = np.concatenate(log.samples) if sum(counts) else np.zeros(0)
    series("monitor/speed/samples", flat, np.repeat(episodes, counts))
    for key, data, col, color in (("model", model, 0, BLUE), ("world", env, 0, RED)):
        style(f"monitor/speed/{key}_mean", f"{key} mean", color)
        series(f"monitor/speed/{key}_mean", data[:, col])
        style(f"monitor/spread/{key}_sd", f"{key} sd", color)
        series(f"monitor/spread/{key}_sd", data[:, 1])


def _monitor_series(scenario: Scenario, log: RunLog, statistic: bool, style: Callable[..., None],
                    series: Callable[..., None]) -> None:  # fmt: skip
    """The monitor's test against its threshold (a detector's statistic, else the p-values against alpha), restarts marked."""
    n = len(log.payoff)
    restarts = [e.episode for e in log.restarts]
    if statistic:
        style("monitor/glr/statistic", "log-likelihood ratio", PURPLE)
        series("monitor/glr/statistic", np.minimum(np.asarray(log.statistic), 10 * scenario.monitor.glr_threshold))
        style("monitor/glr/threshold", "threshold", ORANGE)
        series("monitor/glr/threshold", np.full(n, scenario.monitor.glr_threshold))
        style("monitor/glr/restart", "restart", RED, points=True)
        series("monitor/glr/restart", np.full(len(restarts), scenario.monitor.glr_threshold), restarts)
    else:
        style("monitor/p/p_mean", "p (mean, t-test)", BLUE)
        series("monitor/p/p_mean", log.p_mean)
        style("monitor/p/p_var", "p (variance, F-test)", PURPLE)
        series("monitor/p/p_var", log.p_var)
        style("monitor/p/alpha", "alpha", ORANGE)
        series("monitor/p/alpha", np.full(n, scenario.monitor.alpha))
        style("monitor/p/restart", "restart", RED, points=True)
        series("monitor/p/restart", np.full(len(restarts), scenario.monitor.alpha), restarts)


def _learning_series(rec: rr.RecordingStream, log: RunLog, history: list[dict], style: Callable[..., None],
                     series: Callable[..., None]) -> None:  # fmt: skip
    """The learner's curves on the generation timeline, and its scores on the executed-episode one."""
    n = len(log.payoff)
    gen_at = np.asarray(log.generation)
    log_curves(rec, history, "learning")  # on the generation timeline, and:
    if history and len(gen_at):
        g = np.array([h["generation"] for h in history])
        at = np.searchsorted(gen_at, g + 1) + 1  # the executed episode in which generation g ran
        keep = at <= n
        for k, name, color in (("best", "best (model)", GREEN), ("mean", "mean (model)", GREY)):
            style(f"learning/score/{k}", name, color)
            series(f"learning/score/{k}", np.array([h[k] for h in history])[keep], at[keep])
        style("learning/score/hypothesis", "hypothesis (model)", BLUE)
        series("learning/score/hypothesis", np.array([np.nan if h["hypothesis"] is None else h["hypothesis"]
                                                      for h in history])[keep], at[keep])  # fmt: skip


def _block_series(rec: rr.RecordingStream, scenario: Scenario, result: dict, style: Callable[..., None]) -> None:
    """The block scores, on the executed-episode timeline (at each block's end) and on a block timeline of their own."""
    blk = scenario.anytime.block
    style("blocks/score", "block score", BLUE)
    nb = len(result["blocks"])
    idx = [rr.TimeColumn("executed_episode", sequence=[(b + 1) * blk for b in range(nb)]),
           rr.TimeColumn("block", sequence=np.arange(nb))]  # fmt: skip
    rec.send_columns("blocks/score", indexes=idx, columns=rr.Scalars.columns(scalars=result["blocks"]))


def _effect_series(rec: rr.RecordingStream, log: RunLog, names: list[str], style, series) -> None:
    """Each effect parameter of the learner's model against the physics world's setting, per episode
    (absent: NaN). The physics values come from the scenario, which only this observer reads."""
    n = len(log.payoff)
    for nm in names:
        width = max(len(d[nm]) for d in log.model_effects + log.physics_effects if nm in d)
        for src, rows, color in (("model", log.model_effects, BLUE), ("physics", log.physics_effects, RED)):
            vals = np.full((n, width), np.nan)
            for i, d in enumerate(rows[:n]):
                if nm in d:
                    vals[i, : len(d[nm])] = d[nm]
            for j in range(width):
                part = "" if width == 1 else (" (tracker)", " (target)")[j] if nm in ("speed_lag", "turn_rate_limit") else f" [{j}]"
                style(f"effects/{nm}/{j}/{src}", f"{src}{part}", color)
                series(f"effects/{nm}/{j}/{src}", vals[:, j])


def _events(rec: rr.RecordingStream, log: RunLog) -> None:
    events = [(e.episode, f"restart ({e.reason}): model speed -> N({e.mean:.1f}, {e.sd:.1f})"
               + (f", effects {e.model}" if e.model else ""), "WARN") for e in log.restarts]  # fmt: skip
    events += [(f.episode, f"model fit ({f.reason}): {f.effects} {f.params}, "
                f"{'explained' if f.explained else 'not explained'}, RMS {f.one_step_rms:.2f} vs floor {f.floor:.2f}",
                "INFO") for f in log.model_fits]  # fmt: skip
    events += [(d["episode"], f"disagreement: no model of the catalogue agrees (RMS {d['one_step_rms']:.1f} vs floor "
                f"{d['floor']:.2f}); discovered {[x['formula'] for x in d['discovered']]}", "ERROR")
               for d in log.disagreements]  # fmt: skip
    events += [(a.episode, f"adopted strategy {a.strategy} (generation {a.generation}): "
                f"{a.hypothesis:.3f} vs {a.current:.3f} on the model", "INFO") for a in log.adoptions]  # fmt: skip
    events += [(x.episode, f"speed law refined: N({x.mean:.1f}, {x.sd:.1f}), no restart", "DEBUG") for x in log.refinements]
    events.sort(key=lambda e: e[0])
    if events:
        rec.send_columns("events", indexes=[rr.TimeColumn("executed_episode", sequence=[e[0] for e in events])],
                         columns=rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]))  # fmt: skip
