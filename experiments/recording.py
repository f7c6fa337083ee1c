"""Rerun recordings: an observer of runs, never part of the simulators.

Everything is sent in columns (``send_columns``), one call per entity per episode, because a
``log`` call per step costs far more than the simulation itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from agents.rules import Strategy, to_dict
from agents.sensors import SENSORS
from world.rollout import Trace

_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 49)), np.sin(np.linspace(0, 2 * np.pi, 49))], axis=1)
TRACKER_COLOR, TARGET_COLOR = (40, 140, 255), (255, 90, 60)


class Recording:
    """A stream that writes to a temporary file and moves it into place on :meth:`close`,
    so a crashed run leaves no complete-looking ``.rrd``."""

    def __init__(self, path: Path, app: str, blueprint: rrb.Blueprint | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.rec = rr.RecordingStream(app, recording_id=self.path.stem)
        self.rec.set_log_time_enabled(False)
        self.rec.save(str(self._tmp), default_blueprint=blueprint)

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
        self._tmp.replace(self.path)


def episode_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="world", name="world"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="sensors", name="sensor readings"),
                rrb.TextLogView(origin="decision", name="rule fired"),
            ),
            column_shares=[2, 1],
        ),
        collapse_panels=True,
    )


def rule_text(strategy: Strategy, j: int) -> str:
    if j < 0:
        return "no rule"
    r = to_dict(strategy.take(np.array([j])))["rules"][0]
    cond = " AND ".join(f"{k} in {v}" for k, v in r["if"].items()) or "always"
    return f"rule {j}: IF {cond} THEN turn {r['then']['turn']} speed {r['then']['speed']} (strength {r['strength']:.3f})"


def log_world(
    rec: rr.RecordingStream,
    pos: np.ndarray,
    ids: np.ndarray,
    starts: np.ndarray,
    timeline: str,
    detection_radius: float,
    tracking_distance: float,
) -> None:
    """Both agents' positions and paths, the detection radius (around the target) and the tracking
    distance (around the tracker) for episodes ``ids``; ``pos`` is (E, T+1, agent, xy) and episode
    ``e``'s steps start at ``starts[e]`` on the ``step`` timeline. One call per entity for all episodes."""
    e_n, t1 = pos.shape[:2]
    rows = e_n * t1
    t_idx = (starts[:, None] + np.arange(t1)[None, :]).ravel()
    idx = [rr.TimeColumn("step", sequence=t_idx), rr.TimeColumn(timeline, sequence=np.repeat(ids, t1))]
    first = [rr.TimeColumn("step", sequence=starts), rr.TimeColumn(timeline, sequence=ids)]
    for agent, name, color in ((0, "tracker", TRACKER_COLOR), (1, "target", TARGET_COLOR)):
        p = pos[:, :, agent].reshape(rows, 2)
        rec.send_columns(f"world/{name}", indexes=idx,
                         columns=rr.Points2D.columns(positions=p, radii=np.full(rows, 40.0), colors=[color] * rows))  # fmt: skip
        rec.send_columns(f"world/{name}_path", indexes=first,  # the whole path, from the episode's start
                         columns=rr.LineStrips2D.columns(strips=list(pos[:, :, agent]), colors=[color] * e_n))  # fmt: skip
    for name, agent, radius, color in (("detection_radius", 1, detection_radius, (255, 180, 0)),
                                       ("tracking_distance", 0, tracking_distance, (90, 200, 120))):  # fmt: skip
        centres = pos[:, :, agent].reshape(rows, 2)
        rec.send_columns(f"world/{name}", indexes=idx, columns=rr.LineStrips2D.columns(
            strips=list(centres[:, None, :] + radius * _CIRCLE[None]), colors=[color] * rows))  # fmt: skip


def log_episodes(
    rec: rr.RecordingStream,
    trace: Trace,
    fired: np.ndarray,
    sensed: list[np.ndarray],
    strategies: list[Strategy],
    group: np.ndarray,
    episodes: np.ndarray,
    detection_radius: float,
    tracking_distance: float,
    first_step: int = 0,
) -> int:
    """Log the chosen episodes of one traced batch on the ``episode`` and ``step`` timelines.

    ``step`` runs on across episodes, so scrubbing it plays them one after another.
    Returns the next free step index.
    """
    a = trace.arrays()
    steps = a["cmd_speed"].shape[0]
    values = np.stack(sensed) if sensed else None  # (T, 6, N)
    step = first_step
    pos = np.moveaxis(a["pos"][:, :, episodes, :], 2, 0)  # (E, T+1, agent, xy)
    starts = step + np.arange(len(episodes)) * (steps + 1)
    log_world(rec, pos, np.asarray(episodes), starts, "episode", detection_radius, tracking_distance)
    for i in episodes:
        t_idx = np.arange(step, step + steps + 1)
        sidx = [rr.TimeColumn("step", sequence=t_idx[:-1]), rr.TimeColumn("episode", sequence=np.full(steps, i))]
        raw = {"range": a["read_range"], "bearing_deg": np.rad2deg(a["read_bearing"]),
               "heading_deg": np.rad2deg(a["read_heading"]), "speed": a["read_speed"]}  # fmt: skip
        for k, v in raw.items():
            col = np.where(np.isfinite(v[:, i]), v[:, i], np.nan)
            rec.send_columns(f"sensors/raw/{k}", indexes=sidx, columns=rr.Scalars.columns(scalars=col))
        if values is not None:
            for k, s in enumerate(SENSORS):
                rec.send_columns(
                    f"sensors/coarse/{s.name}", indexes=sidx, columns=rr.Scalars.columns(scalars=values[:, k, i] * 1.0)
                )
        st = strategies[group[i]]
        rec.send_columns("decision", indexes=sidx, columns=rr.TextLog.columns(text=[rule_text(st, j) for j in fired[i]]))
        step += steps + 1
    return step


def run_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="world", name="physics episodes"),
                rrb.TextLogView(origin="events", name="restarts and adoptions"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="execution", name="payoff and strategy per executed episode"),
                rrb.TimeSeriesView(origin="monitor", name="monitor: samples and p-values"),
                rrb.TimeSeriesView(origin="model", name="model parameters vs environment"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="learning/score", name="learner per generation"),
                rrb.TimeSeriesView(origin="blocks", name="block evaluation (1000 physics episodes)"),
            ),
        ),
        collapse_panels=True,
    )


def record_run(path: Path, scenario, result: dict, log, history: list[dict], block_env: list) -> None:  # noqa: ANN001
    """One recording per run of the anytime study; every series goes in as columns."""
    from experiments.learn import log_curves  # noqa: PLC0415

    r = Recording(path, "anytime-run", run_blueprint())
    rec = r.rec
    task = scenario.world.task
    if log.traces:
        ks = np.array([k for k, _ in log.traces])
        pos = np.stack([p for _, p in log.traces])  # (E, T+1, agent, xy)
        starts = (ks - 1) * pos.shape[1]
        log_world(rec, pos, ks, starts, "executed_episode", task.detection_radius, task.tracking_distance)
    n = len(log.payoff)
    ep = [rr.TimeColumn("executed_episode", sequence=np.arange(1, n + 1))]

    def series(entity: str, values) -> None:  # noqa: ANN001
        rec.send_columns(entity, indexes=ep, columns=rr.Scalars.columns(scalars=np.asarray(values, float)))

    series("execution/payoff", log.payoff)
    series("execution/strategy_id", log.strategy_id)
    env, model = np.asarray(log.env), np.asarray(log.model)
    series("model/environment_mean", env[:, 0])
    series("model/environment_sd", env[:, 1])
    series("model/model_mean", model[:, 0])
    series("model/model_sd", model[:, 1])
    series("monitor/p_mean", log.p_mean)
    series("monitor/p_var", log.p_var)
    counts = [len(s) for s in log.samples]
    series("monitor/samples_per_episode", counts)
    flat = np.concatenate(log.samples) if sum(counts) else np.zeros(0)
    if len(flat):
        rec.send_columns("monitor/speed_samples", indexes=[rr.TimeColumn("executed_episode", sequence=np.repeat(
            np.arange(1, n + 1), counts))], columns=rr.Scalars.columns(scalars=flat))  # fmt: skip
    events = [(e["episode"], f"restart: model speed -> N({e['mean']:.1f}, {e['sd']:.1f})", "WARN") for e in log.restarts]
    events += [(a["episode"], f"adopted strategy {a['strategy']} (generation {a['generation']}): "
                f"{a['hypothesis']:.3f} vs {a['current']:.3f} on the model", "INFO") for a in log.adoptions]  # fmt: skip
    events.sort(key=lambda e: e[0])
    if events:
        rec.send_columns("events", indexes=[rr.TimeColumn("executed_episode", sequence=[e[0] for e in events])],
                         columns=rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]))  # fmt: skip
    log_curves(rec, history, "learning")
    blk = scenario.anytime.block
    bidx = [rr.TimeColumn("executed_episode", sequence=[(b + 1) * blk for b in range(len(result["blocks"]))]),
            rr.TimeColumn("block", sequence=np.arange(len(result["blocks"])))]  # fmt: skip
    rec.send_columns("blocks/score", indexes=bidx, columns=rr.Scalars.columns(scalars=result["blocks"]))
    r.close()
