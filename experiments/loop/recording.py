"""The recording of one anytime run: physics episodes, monitor, model, adoptions and block scores."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..config.scenario import Scenario
from ..runtime.recording import Recording, log_curves, log_world
from .execution import RunLog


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
                rrb.TimeSeriesView(origin="effects", name="model effects: fitted vs physics"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="learning/score", name="learner per generation"),
                rrb.TimeSeriesView(origin="blocks", name="block evaluation (1000 physics episodes)"),
            ),
        ),
        collapse_panels=True,
    )


def record_run(path: Path, scenario: Scenario, result: dict, log: RunLog, history: list[dict]) -> None:
    """One recording per run of the anytime study; every series goes in as columns."""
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

    def series(entity: str, values) -> None:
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
    _effect_series(rec, ep, log)
    events = [(e["episode"], f"restart ({e.get('reason', 'speed')}): model speed -> N({e['mean']:.1f}, {e['sd']:.1f})"
               + (f", effects {e['model']}" if e.get("model") else ""), "WARN") for e in log.restarts]  # fmt: skip
    events += [(f["episode"], f"model fit ({f['reason']}): {f['effects']} {f['params']}, "
                f"{'explained' if f['explained'] else 'not explained'}, RMS {f['one_step_rms']:.2f} vs floor {f['floor']:.2f}",
                "INFO") for f in log.model_fits]  # fmt: skip
    events += [(d["episode"], f"disagreement: no model of the catalogue agrees (RMS {d['one_step_rms']:.1f} vs floor "
                f"{d['floor']:.2f}); discovered {[x['formula'] for x in d['discovered']]}", "ERROR")
               for d in log.disagreements]  # fmt: skip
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


def _effect_series(rec: rr.RecordingStream, ep: list, log: RunLog) -> None:
    """Each effect parameter of the learner's model against the physics world's setting, per episode
    (absent: NaN). The physics values come from the scenario, which only this observer reads."""
    n = len(log.payoff)
    names = sorted({k for d in log.model_effects + log.physics_effects for k in d})
    for nm in names:
        width = max(len(d[nm]) for d in log.model_effects + log.physics_effects if nm in d)
        for src, rows in (("model", log.model_effects), ("physics", log.physics_effects)):
            vals = np.full((n, width), np.nan)
            for i, d in enumerate(rows[:n]):
                if nm in d:
                    vals[i, : len(d[nm])] = d[nm]
            for j in range(width):
                rec.send_columns(f"effects/{nm}/{j}/{src}", indexes=ep, columns=rr.Scalars.columns(scalars=vals[:, j]))
