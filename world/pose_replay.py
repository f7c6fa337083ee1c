"""The kinematic model stepped from measured poses: the compiled loop of the monitor's state estimator.

Each step starts from the measured pose where there is one (else from the model's own prediction) with the
model's own velocity, turn rate and last command, carried from the step before (``monitor.estimate`` says
why). One agent, the tracker: its commands are the only ones a deployment records.
"""

from __future__ import annotations

import numpy as np

from . import task as T
from .borrowed import borrowed
from .model import M_LAG, M_RESIDUAL, move_one, step_kept
from .residual_terms import WIDTH


@T.jit
def replay_poses(meas, seen, act_turn, act_speed, delay, wx, wy, m, states, pred, cmd, start):
    """In place, per episode ``i``: ``states[t, i]`` (x, y, heading, vx, vy, turn rate) each step starts with
    (velocity on the ground), ``pred[t, i]`` (x, y, heading, ground speed) the step's prediction, ``cmd[t, i]``
    the (heading, speed) commanded, ``start[i]`` the step the velocity started at (at the second measured pose that
    has one after it, from its neighbours; -1 if never). ``meas`` (T+1, N, 3) and ``seen`` (T+1, N) are the
    measured poses; ``m`` the agent's row of :attr:`KinematicModel.tables`; (wx, wy) the water's velocity under it."""
    steps, n = act_turn.shape
    f = np.empty(4 * WIDTH)
    kept = np.empty((int(m[M_LAG]), 2))  # the commands given before (world.model.step_kept)
    mb, plain = borrowed(m), m[M_RESIDUAL] == 0.0  # the row borrowed: each call costs no reference counts
    for i in range(n):
        px = py = hd = vx = vy = np.nan
        kept[:, :] = np.nan
        tr = 0.0
        start[i] = -1
        before = -1  # the last measured pose before this step
        for t in range(steps + 1):
            if t < steps and start[i] < 0 and seen[t, i] and before >= 0:
                later = t + 1
                while later <= steps and not seen[later, i]:
                    later += 1
                if later <= steps:  # the velocity and turn rate at this pose: centred differences of its neighbours
                    g = float(later - before)
                    gx, gy = (meas[later, i, 0] - meas[before, i, 0]) / g, (meas[later, i, 1] - meas[before, i, 1]) / g
                    vx, vy = gx - wx, gy - wy
                    tr = T.wrap(meas[later, i, 2] - meas[before, i, 2]) / g
                    kept[:, 0], kept[:, 1] = 0.0, np.sqrt(gx * gx + gy * gy)  # as before a first command
                    start[i] = t
            if seen[t, i]:
                px, py, hd = meas[t, i, 0], meas[t, i, 1], meas[t, i, 2]
                before = t
            states[t, i, 0], states[t, i, 1], states[t, i, 2] = px, py, hd  # in place: a view costs reference counts
            states[t, i, 3], states[t, i, 4], states[t, i, 5] = vx + wx, vy + wy, tr
            if t == steps:
                break
            if t >= delay:
                turn, spd = act_turn[t - delay, i], act_speed[t - delay, i]
            else:  # until the first command lands, the tracker holds its speed through the water
                turn, spd = 0.0, np.sqrt(vx * vx + vy * vy)
            ch = T.tracker_heading(hd, turn)
            cmd[t, i, 0], cmd[t, i, 1] = ch, spd
            if plain:  # no residual reads the kept commands (step_kept's own first test)
                px, py, hd, tr, vx, vy, _ = move_one(px, py, hd, tr, vx, vy, ch, spd, mb)
            else:
                px, py, hd, tr, vx, vy, _ = step_kept(px, py, hd, tr, vx, vy, kept, ch, spd, mb, f)
            gx, gy = vx + wx, vy + wy
            pred[t, i, 0], pred[t, i, 1], pred[t, i, 2], pred[t, i, 3] = px, py, hd, np.sqrt(gx * gx + gy * gy)


@T.jit
def pose_rows(meas_trk, meas_tgt, states, pred, act_speed, read_range, bias, counted, out):
    """In place, ``out`` (9, T, N): the residual rows of the predictions ``replay_poses`` made, as
    ``monitor.replay.rows`` gives them for a deployment's record (the tracker's along-track, cross-track and
    speed-weighted heading rows, the range reading's against both measured poses; NaN where nothing is
    measured or the step does not count). One pass, no temporaries: the estimator's residual is the fits' inner loop."""
    steps, n = act_speed.shape
    out[:] = np.nan
    for t in range(steps):
        for i in range(n):
            if counted[t, i]:
                ex, ey = pred[t, i, 0] - meas_trk[t + 1, i, 0], pred[t, i, 1] - meas_trk[t + 1, i, 1]
                c, s = np.cos(states[t, i, 2]), np.sin(states[t, i, 2])
                out[0, t, i] = ex * c + ey * s
                out[1, t, i] = -ex * s + ey * c
                out[2, t, i] = T.wrap_round(pred[t, i, 2] - meas_trk[t + 1, i, 2]) * np.abs(act_speed[t, i])
            r = read_range[t, i]
            if np.isfinite(r):
                d = np.hypot(meas_tgt[t, i, 0] - meas_trk[t, i, 0], meas_tgt[t, i, 1] - meas_trk[t, i, 1])
                out[8, t, i] = r - max(d + bias, 0.0) if d == d else np.nan
