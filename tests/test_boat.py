"""Physical checks of the boat, the default vehicle: its response follows from forces, not from a set lag or clamp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from anytime_learning.experiments.config.scenario import ConfigError, load
from anytime_learning.world import task as T
from anytime_learning.world.errors import InputError
from anytime_learning.world.params import Obstacles, PhysicsParams, Rock
from anytime_learning.world.physics import PhysicsWorld
from tests.conftest import replace

FAR = 1e6  # the target sits far away, out of every obstacle's way


def _world(params: PhysicsParams, x0=(0.0, 0.0), heading=0.0, speed=0.0, target=(FAR, FAR)) -> PhysicsWorld:
    w = PhysicsWorld(params)
    pos = np.array([[list(x0)], [list(target)]], dtype=float)
    w.reset(T.Placement(pos=pos, heading=np.array([[heading], [0.0]]), speed=np.array([[speed], [0.0]])))
    return w


def _drive(w: PhysicsWorld, steps: int, speed: float, turn_deg: float = 0.0) -> dict[str, np.ndarray]:
    """Command ``speed`` and a heading ``turn_deg`` ahead of the tracker's, every step; the tracker's track."""
    out = {"speed": [w.speed[0, 0]], "pos": [w.pos[0, 0].copy()], "heading": [w.heading[0, 0]]}
    for _ in range(steps):
        w.move(T.wrap_angle(w.heading + np.array([[np.deg2rad(turn_deg)], [0.0]])), np.array([[speed], [0.0]]))
        out["speed"].append(w.speed[0, 0])
        out["pos"].append(w.pos[0, 0].copy())
        out["heading"].append(w.heading[0, 0])
    return {k: np.array(v) for k, v in out.items()}


def test_top_speed_solves_thrust_equals_drag(normal) -> None:
    b = normal.world.physics.boat.tracker
    drag = lambda u: b.surge_linear * u + b.surge_quadratic * u * u
    top = brentq(lambda u: min(b.max_thrust, b.max_power / u) - drag(u), 1.0, 1e5)
    run = _drive(_world(normal.world.physics), 30, speed=5000.0)
    assert run["speed"][-1] == pytest.approx(top, rel=1e-3), (run["speed"][-1], top)
    assert 600.0 < top < 800.0  # the top speed command (600) is within reach


def _best_lag_residual(speed: np.ndarray, start: float, cmd: float) -> tuple[float, float]:
    """The time constant of the best-fitting first-order lag to ``speed`` (per step), and its RMS residual."""
    t = np.arange(len(speed))
    rms = lambda tau: np.sqrt(np.mean((cmd + (start - cmd) * np.exp(-t / tau) - speed) ** 2))
    best = minimize_scalar(rms, bounds=(1e-3, 20.0), method="bounded")
    return best.x, best.fun


def test_the_speed_step_response_is_not_a_first_order_lag(normal) -> None:
    """One lag for all steps, as the model's extension would have: the residual of the best one is material."""
    runs = [(0.0, 600.0), (0.0, 150.0), (600.0, 0.0), (300.0, 450.0)]
    speeds = [_drive(_world(normal.world.physics, speed=s0), 6, speed=s1)["speed"] for s0, s1 in runs]
    t = np.arange(7)

    def total(tau: float) -> float:
        err = [s0 + (s1 - s0) * (1 - np.exp(-t / tau)) - v for (s0, s1), v in zip(runs, speeds, strict=True)]
        return float(np.sqrt(np.mean(np.concatenate(err) ** 2)))

    best = minimize_scalar(total, bounds=(1e-3, 20.0), method="bounded")
    step = np.mean([abs(s1 - s0) for s0, s1 in runs])
    assert best.fun > 0.03 * step, (best.x, best.fun)  # a lag cannot fit a thrust-, power- and drag-shaped response
    for (s0, s1), v in zip(runs, speeds, strict=True):  # yet each is within 10% of the step after three steps
        assert abs(v[3] - s1) < 0.1 * abs(s1 - s0), (s0, s1, v)


def _circle_radius(pos: np.ndarray) -> float:
    """Radius of the least-squares circle through points (k, 2)."""
    x, y = pos[:, 0], pos[:, 1]
    a = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    (cx, cy, c), *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    return float(np.sqrt(c + cx * cx + cy * cy))


def test_the_turning_circle_grows_with_speed_and_a_boat_at_rest_cannot_turn(normal) -> None:
    radii = []
    for v in (100.0, 200.0, 400.0, 600.0):
        run = _drive(_world(normal.world.physics, speed=v), 14, speed=v, turn_deg=90.0)  # the hardest turn asked
        radii.append(_circle_radius(run["pos"][6:]))
    assert np.all(np.diff(radii) > 0), radii
    still = _drive(_world(normal.world.physics), 5, speed=0.0, turn_deg=90.0)
    assert np.all(still["heading"] == still["heading"][0]) and np.all(still["pos"] == 0.0)


def _rocky(normal, **kw) -> PhysicsParams:
    return replace(normal.world.physics, obstacles=Obstacles(rocks=(Rock(x=1500.0, y=0.0, radius=300.0),), **kw))


@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_a_boat_that_hits_a_rock_stops_or_slides_and_never_passes_through(normal, friction) -> None:
    params = _rocky(normal, friction=friction)
    for y0 in (0.0, 150.0):  # head on, and a glancing blow that slides round the rock
        w = _world(params, speed=600.0, x0=(0.0, y0))
        d = []
        for _ in range(12):
            w.move(np.array([[0.0], [0.0]]), np.array([[600.0], [0.0]]))
            d.append(np.hypot(*(w.pos[0, 0] - (1500.0, 0.0))))
        assert min(d) > 300.0 - 20.0, d  # the hull sinks at most its own radius into the rock before contact pushes it out
        assert w.pos[0, 0, 0] < 1500.0 or abs(w.pos[0, 0, 1]) > 300.0  # not through it
        if y0 == 0.0:
            assert abs(w.pos[0, 0, 0] - (1500.0 - 320.0)) < 15.0  # head on: it stops at the rock
        else:
            assert abs(w.pos[0, 0, 1]) > 300.0  # glancing: it slid along the rock and round it (friction may spin it)


def test_a_rock_in_the_line_of_sight_reads_out_of_range(normal) -> None:
    from anytime_learning.world.rollout import Episodes
    from anytime_learning.world.task import draw_noise

    noise = draw_noise(np.random.default_rng(0), 200, normal.world.task.steps)
    for params, blocked in ((normal.world.physics, False), (_rocky(normal), True)):
        w = PhysicsWorld(params)
        ep = Episodes(w, normal.world.task, normal.world.target, noise)
        r = ep.readings().range
        assert (w.occluded() is not None) == blocked
        # placement never starts an episode without a line of sight
        assert np.all(np.isfinite(r) | (np.hypot(*(w.pos[1] - w.pos[0]).T) >= normal.world.task.sensor_range))
    # put a rock between the agents by hand: the range reads out of range, the geometry is otherwise clear
    w = _world(_rocky(normal), x0=(0.0, 0.0), target=(3000.0, 0.0))
    w._state[1, 0, 1:3] = (2500.0, 0.0)
    w._publish()
    assert w.occluded()[0]
    w._state[1, 0, 1:3] = (800.0, 0.0)
    w._publish()
    assert not w.occluded()[0]


def test_placement_moves_an_episode_clear_of_the_rocks_or_says_why_it_cannot(normal) -> None:
    rock = Obstacles(rocks=(Rock(x=0.0, y=0.0, radius=400.0),))
    w = _world(replace(normal.world.physics, obstacles=rock), x0=(0.0, 0.0), target=(900.0, 0.0))
    gap = w.pos[1, 0] - w.pos[0, 0]
    assert np.allclose(gap, (900.0, 0.0))  # moved as a whole
    assert np.hypot(*w.pos[0, 0]) > 420.0 and not w.occluded()[0]
    wall = Obstacles(rocks=(Rock(x=0.0, y=0.0, radius=1e5),))
    with pytest.raises(InputError, match="world.physics.obstacles: no clear start"):
        _world(replace(normal.world.physics, obstacles=wall))


@pytest.mark.parametrize(
    "text,key",
    [
        ("boat:\n      tracker:\n        max_power: 0", "world.physics.boat.tracker.max_power"),
        ("boat:\n      target:\n        surge_linear: -0.1", "world.physics.boat.target.surge_linear"),
        ("boat:\n      tracker:\n        max_rudder_deg: .inf", "world.physics.boat.tracker.max_rudder_deg"),
        ("vehicle: car", "world.physics.vehicle"),
        ("obstacles:\n      rocks: [{x: 0, y: 0, radius: 0}]", "world.physics.obstacles.rocks[0].radius"),
        ("obstacles:\n      rocks: [{x: 0, y: 0, radius: .inf}]", "world.physics.obstacles.rocks[0].radius"),
        ("obstacles:\n      rocks: [{x: 0, y: 0, radius: 20}]", "world.physics.obstacles.rocks[0].radius"),
        ("effects:\n      current: {velocity: [1, 2], shear: 5}", "world.physics.effects.current.shear"),
        ("obstacles:\n      rocks: [{x: 0, y: 0, radius: 100000}]", "world.physics.obstacles: no clear start"),
    ],
)
def test_bad_vehicle_and_obstacle_settings_are_one_line_errors(tmp_path, text, key) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(f"extends: normal\nworld:\n  physics:\n    {text}\n")
    with pytest.raises(ConfigError) as e:
        load(f)
    assert str(e.value).startswith(f"{f}: {key}") and "\n" not in str(e.value), str(e.value)


def test_a_spatial_current_is_physics_only(tmp_path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text("extends: normal\nworld:\n  model:\n    extensions:\n      current: {velocity: [1, 2], vortex_speed: 50}\n")
    with pytest.raises(ConfigError, match="world.model.extensions: current: the model's current is uniform"):
        load(f)


def test_a_shear_current_carries_bodies_with_the_water(normal) -> None:
    from anytime_learning.world.effects import Current, Effects

    params = replace(normal.world.physics, effects=Effects(current=Current(velocity=(0.0, 0.0), shear=0.1)))
    up = _drive(_world(params, x0=(0.0, 1000.0)), 8, speed=0.0)
    down = _drive(_world(params, x0=(0.0, -1000.0)), 8, speed=0.0)
    # a boat at rest in the water drifts with it: +100 per step at y = 1000, -100 at y = -1000
    assert up["pos"][-1, 0] > 500.0 and down["pos"][-1, 0] < -500.0


# Hulls no shipped scenario uses: the laws that follow from the forces for any hull. (How far the speed response is from
# a first-order lag depends on the hull: material where thrust or power bind, as on the default boat; with ample thrust
# the autopilot's proportional loop makes it nearly one. The turning circle grows with the speed the boat holds in the
# turn, which a heavy hull cannot raise above a point however fast it is told to go.)
OTHER_HULLS = {
    "heavy, weak rudder": dict(mass=4.0, moment=4.0, max_thrust=900.0, max_power=3.0e5, rudder_gain=0.05),
    "light, low power": dict(
        mass=0.5,
        moment=0.3,
        max_thrust=300.0,
        max_power=1.2e5,
        surge_linear=0.1,
        sway_linear=3.0,
        rudder_gain=0.02,
        max_rudder_deg=25.0,
    ),
    "draggy, strong": dict(max_thrust=1500.0, max_power=6.0e5, surge_linear=0.6, surge_quadratic=1.5e-3, yaw_linear=8.0),
}


def _hull(normal, **kw) -> PhysicsParams:
    boat = normal.world.physics.boat
    return replace(normal.world.physics, boat=replace(boat, tracker=replace(boat.tracker, **kw)))


@pytest.mark.parametrize("hull", list(OTHER_HULLS))
def test_other_hulls_keep_the_physics(normal, hull) -> None:
    params = _hull(normal, **OTHER_HULLS[hull])
    b = params.boat.tracker
    drag = lambda u: b.surge_linear * u + b.surge_quadratic * u * u
    top = brentq(lambda u: min(b.max_thrust, b.max_power / u) - drag(u), 1.0, 1e5)
    assert _drive(_world(params), 40, speed=5000.0)["speed"][-1] == pytest.approx(top, rel=1e-3)
    turns = [_drive(_world(params, speed=f * top), 14, speed=f * top, turn_deg=90.0) for f in (0.2, 0.4, 0.7, 0.95)]
    held = np.array([r["speed"][6:].mean() for r in turns])  # the speed the boat holds in its hardest turn
    radii = np.array([_circle_radius(r["pos"][6:]) for r in turns])
    faster = np.diff(held) > 0.02 * held[1:]
    assert np.all(np.diff(radii)[faster] > 0), (held, radii)  # where the boat turns faster it turns wider
    still = _drive(_world(params), 5, speed=0.0, turn_deg=90.0)
    assert np.all(still["heading"] == still["heading"][0])
    rock = replace(params, obstacles=Obstacles(rocks=(Rock(x=1500.0, y=0.0, radius=300.0),)))
    w = _world(rock, speed=top)
    d = []
    for _ in range(12):
        w.move(np.array([[0.0], [0.0]]), np.array([[top], [0.0]]))
        d.append(np.hypot(*(w.pos[0, 0] - (1500.0, 0.0))))
    travel = top / params.substeps  # Chipmunk has no continuous collision: a body can sink one sub-step's travel into it
    assert min(d) > 300.0 + 20.0 - travel and w.pos[0, 0, 0] < 1500.0, (d, travel)
