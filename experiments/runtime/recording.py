"""Rerun recordings: an observer of runs, never part of the simulators.

Everything is sent in columns (``send_columns``), one call per entity per episode, because a
``log`` call per step costs far more than the simulation itself.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...agents.rules import Strategy, to_dict
from ...agents.sensors import SENSORS
from ...world.errors import InputError
from ...world.params import Obstacles
from ...world.rollout import Trace
from .files import write_bytes_atomic

_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 49)), np.sin(np.linspace(0, 2 * np.pi, 49))], axis=1)
TRACKER_COLOR, TARGET_COLOR = (40, 140, 255), (255, 90, 60)


FLUSH_S = 120.0
RRD_MAGIC = b"RRF2"


def refuse_destination(path: Path) -> None:
    """A recording replaces only a recording: never a folder, a device, a FIFO or someone's file."""
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise InputError(f"{path}: is not a regular file; a recording is written to a FILE.rrd")
    if path.exists():
        with open(path, "rb") as f:
            head = f.read(len(RRD_MAGIC))
        if head != RRD_MAGIC:
            raise InputError(f"{path}: exists and is not a Rerun recording; remove it or choose another FILE.rrd")


class Recording:
    """A stream held in memory and written on :meth:`close` as one atomic file (temporary, then
    rename), so a crashed run leaves no complete-looking ``.rrd``. Rerun's own file sink is not used:
    on a full disk it can hang, and its errors come from a writer thread. Used as a context manager,
    a failure while logging writes nothing; a failure to write (a full disk) is one line."""

    def __init__(self, path: Path, app: str, blueprint: rrb.Blueprint | None = None) -> None:
        self.path = Path(path)
        refuse_destination(self.path)
        self.rec = rr.RecordingStream(app, recording_id=self.path.stem)
        self.rec.set_log_time_enabled(False)
        self._memory = self.rec.memory_recording()
        if blueprint is not None:
            self.rec.send_blueprint(blueprint, make_active=False, make_default=True)

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, kind: type | None, *_: object) -> None:
        if kind is None:
            self.close()
        else:
            self.discard()

    def discard(self) -> None:
        """Stop recording; nothing is written."""
        with contextlib.suppress(Exception):
            self.rec.disconnect()

    def close(self) -> None:
        try:
            self.rec.flush(timeout_sec=FLUSH_S)
            data = self._memory.drain_as_bytes()
        except RuntimeError as e:
            raise InputError(f"{self.path}: cannot encode the recording ({str(e).splitlines()[0][:80]})") from None
        finally:
            self.discard()
        write_bytes_atomic(self.path, data)  # a full disk: one line naming the file, no temporary left


def beside(world: rrb.Spatial2DView, panels: list, shares: list[int]) -> rrb.Blueprint:
    """A view of the world beside a column of panels: the layout of the episode recordings."""
    return rrb.Blueprint(rrb.Horizontal(world, rrb.Vertical(*panels), column_shares=shares), collapse_panels=True)


def episode_blueprint() -> rrb.Blueprint:
    """Episodes of ``evaluate --record``: each view one scale (distances, angles, speeds, sensor steps)."""
    panels = [
        rrb.TimeSeriesView(origin="sensors/raw/range", name="range reading (distance)"),
        rrb.TimeSeriesView(origin="sensors/raw/angles", name="bearing and relative heading (deg)"),
        rrb.TimeSeriesView(origin="sensors/raw/speed", name="target speed reading"),
        rrb.TimeSeriesView(origin="sensors/coarse", name="coarse sensor values the rules see (steps)"),
        rrb.TimeSeriesView(origin="vehicle/thrust", name="thrust (force; ideal vehicle: along the heading)"),
        rrb.TimeSeriesView(origin="vehicle/rudder_deg", name="rudder angle (deg; ideal vehicle: torque)"),
        rrb.TextLogView(origin="decision", name="rule fired"),
    ]
    return beside(rrb.Spatial2DView(origin="world", name="world (tracker blue, target red)"), panels, [2, 1])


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


def log_obstacles(rec: rr.RecordingStream, obstacles: Obstacles | None) -> None:
    """The rocks and shores, once, as outlines (static: they never move)."""
    if obstacles is None or not obstacles.any:
        return
    strips = [np.array([r.x, r.y]) + r.radius * _CIRCLE for r in obstacles.rocks]
    for sh in obstacles.shores:
        a, b = np.asarray(sh.start, float), np.asarray(sh.end, float)
        d = (b - a) / max(np.hypot(*(b - a)), 1e-9)
        n = np.array([-d[1], d[0]]) * sh.radius
        strips.append(np.array([a + n, b + n, b - n, a - n, a + n]))
    rec.log("world/obstacles", rr.LineStrips2D(strips, colors=[(120, 120, 120)] * len(strips)), static=True)


def log_sight(rec: rr.RecordingStream, pos: np.ndarray, occluded: np.ndarray, idx: list) -> None:
    """The tracker's line of sight, drawn at the steps where an obstacle blocks it (``pos`` (T+1, agent, xy))."""
    t = occluded.shape[0]
    strips = [pos[k] if occluded[k] else np.zeros((0, 2)) for k in range(t)]
    rec.send_columns("world/line_of_sight_blocked", indexes=idx,
                     columns=rr.LineStrips2D.columns(strips=strips, colors=[(200, 200, 200)] * t))  # fmt: skip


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
    obstacles: Obstacles | None = None,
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
    log_obstacles(rec, obstacles)
    for i in episodes:
        t_idx = np.arange(step, step + steps + 1)
        sidx = [rr.TimeColumn("step", sequence=t_idx[:-1]), rr.TimeColumn("episode", sequence=np.full(steps, i))]
        raw = {"range/range": a["read_range"], "angles/bearing_deg": np.rad2deg(a["read_bearing"]),
               "angles/heading_deg": np.rad2deg(a["read_heading"]), "speed/speed": a["read_speed"]}  # fmt: skip
        for k, v in raw.items():
            col = np.where(np.isfinite(v[:, i]), v[:, i], np.nan)
            rec.send_columns(f"sensors/raw/{k}", indexes=sidx, columns=rr.Scalars.columns(scalars=col))
        if values is not None:
            for k, s in enumerate(SENSORS):
                rec.send_columns(
                    f"sensors/coarse/{s.name}", indexes=sidx, columns=rr.Scalars.columns(scalars=values[:, k, i] * 1.0)
                )
        if "occluded" in a:
            log_sight(rec, a["pos"][:-1, :, i], a["occluded"][:, i], sidx)
        if "actuators" in a:
            for agent, name in ((0, "tracker"), (1, "target")):
                thrust, rudder = a["actuators"][:, agent, i, 0], a["actuators"][:, agent, i, 1]
                rec.send_columns(f"vehicle/thrust/{name}", indexes=sidx, columns=rr.Scalars.columns(scalars=thrust))
                rec.send_columns(f"vehicle/rudder_deg/{name}", indexes=sidx, columns=rr.Scalars.columns(scalars=np.rad2deg(rudder)))
        st = strategies[group[i]]
        rec.send_columns("decision", indexes=sidx, columns=rr.TextLog.columns(text=[rule_text(st, j) for j in fired[i]]))
        step += steps + 1
    return step


def record_curves(path: Path, history: list[dict], prefix: str = "learning") -> None:
    bp = rrb.Blueprint(
        rrb.Vertical(
            rrb.TimeSeriesView(origin=f"{prefix}/score", name="fitness and hypothesis"),
            rrb.TimeSeriesView(origin=f"{prefix}/rules", name="rules per strategy"),
            rrb.TimeSeriesView(origin=f"{prefix}/operators", name="operator counts"),
        ),
        collapse_panels=True,
    )
    styles = {"best": (40, 160, 80), "mean": (130, 130, 130), "hypothesis": (40, 100, 220)}
    with Recording(path, "anytime-learn", bp) as rec:
        for k, color in styles.items():
            rec.rec.log(f"{prefix}/score/{k}", rr.SeriesLines(names=k, colors=[color], widths=1.5), static=True)
        log_curves(rec.rec, history, prefix)


def log_curves(rec, history: list[dict], prefix: str = "learning") -> None:
    if not history:
        return
    gen = np.array([r["generation"] for r in history])
    idx = [rr.TimeColumn("generation", sequence=gen)]
    for k in ("best", "mean"):
        rec.send_columns(f"{prefix}/score/{k}", indexes=idx, columns=rr.Scalars.columns(scalars=[r[k] for r in history]))
    hyp = np.array([np.nan if r["hypothesis"] is None else r["hypothesis"] for r in history])
    rec.send_columns(f"{prefix}/score/hypothesis", indexes=idx, columns=rr.Scalars.columns(scalars=hyp))
    rec.send_columns(f"{prefix}/rules", indexes=idx, columns=rr.Scalars.columns(scalars=[r["rules"] for r in history]))
    for o in sorted({k for r in history for k in r["operators"]}):
        vals = [r["operators"].get(o, 0) * 1.0 for r in history]
        rec.send_columns(f"{prefix}/operators/{o}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
