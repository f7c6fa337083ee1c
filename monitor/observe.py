"""What the execution system can observe of the target in one physics episode.

The monitor samples the target's speed as the tracker's speed sensor reads it, two steps after
the target changes course (the paper's monitor measures the speed when the target changes
direction; two steps let the physics target's lag settle), and only while the target has not
detected the tracker (a fleeing target says nothing about its random walk). The target's turn
is the change of its heading, as the tracker senses it, over the same two steps.
"""

from __future__ import annotations

import numpy as np

from ..world.task import wrap_angle


def target_samples(trace: dict[str, np.ndarray], episode: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(speed samples, turn samples in degrees) from a traced episode (``Trace.arrays()``)."""
    drawn = trace["speed_drawn"][:, episode]  # (T,) new course drawn at step t
    detected = trace["detected"][:, episode]  # after step t
    speed = trace["read_speed"][:, episode]  # reading at the start of step t
    own = trace["heading"][:-1, 0, episode]  # tracker heading at the start of step t
    course = own + trace["read_heading"][:, episode]  # the target's heading as sensed
    steps = len(drawn)
    speeds, turns = [], []
    for t in np.nonzero(drawn)[0]:
        if t + 2 >= steps or drawn[t + 1] or detected[min(t + 1, steps - 1)]:
            continue
        speeds.append(speed[t + 2])
        turns.append(np.rad2deg(wrap_angle(course[t + 2] - course[t])))
    return np.asarray(speeds), np.asarray(turns)
