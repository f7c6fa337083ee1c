import numpy as np

from anytime_learning.world import task as T


def test_payoff_is_full_at_75_percent_else_fraction() -> None:
    task = T.TaskParams()
    tracked = np.zeros((3, 20), bool)
    tracked[0, :15] = True  # 75% -> 1
    tracked[1, :14] = True  # 70% -> 0.7
    np.testing.assert_allclose(T.payoff(task, tracked), [1.0, 0.7, 0.0])


def test_episode_rows_do_not_depend_on_batch_size() -> None:
    a = T.draw_noise(np.random.default_rng(3), 10, 20)
    b = T.draw_noise(np.random.default_rng(3), 100, 20)
    np.testing.assert_array_equal(a.u, b.u[:10])
    np.testing.assert_array_equal(a.steps, b.steps[:, :, :10])
    r = b.subset(np.arange(10)).repeat(3)  # shared draws, indexed
    np.testing.assert_array_equal(r.u, np.tile(a.u, (3, 1)))
    np.testing.assert_array_equal(r.steps[:, :, r.rows], np.tile(a.steps, (1, 1, 3)))


def test_detection_needs_closeness_and_speed() -> None:
    task = T.TaskParams()
    c = T.constants(task)
    z = np.zeros((1, 10, 4))  # detection draw 0: detected whenever p > 0
    pos = np.zeros((2, 4, 2))
    pos[T.TARGET, :, 0] = [500, 500, 1200, 999]
    speed = np.array([300.0, 0.0, 600.0, 600.0])
    det = np.zeros(4, bool)
    at = np.full(4, -1)
    tracked = np.zeros((4, 1), bool)
    T.detect_and_track(c, z, np.arange(4), 0, pos, speed, det, at, tracked)
    assert det.tolist() == [True, False, False, True]
    assert tracked[:, 0].all()


def test_target_flees_away_from_tracker_once_detected() -> None:
    task = T.TaskParams()
    z = np.full((1, 10, 1), 0.5)
    cmd_h, cmd_s = np.zeros((2, 1)), np.zeros((2, 1))
    pos = np.zeros((2, 1, 2))
    pos[T.TARGET, 0] = [0.0, 100.0]  # target north of the tracker
    drawn = np.zeros(1, bool)
    T.target_command(T.constants(task), 250.0, 10.0, z, np.arange(1), 0, cmd_h, cmd_s, np.array([True]), pos, drawn)
    assert np.isclose(cmd_h[T.TARGET, 0], np.pi / 2) and cmd_s[T.TARGET, 0] == task.flee_speed


def test_detection_floor_lets_a_still_tracker_be_seen() -> None:
    task = T.TaskParams(detection_floor=0.25)
    z = np.full((1, 10, 2), 0.1)  # detection draw 0.1
    pos = np.zeros((2, 2, 2))
    pos[T.TARGET, :, 0] = [200.0, 800.0]  # p = 0.8 * 0.25 = 0.2 and 0.2 * 0.25 = 0.05 for a still tracker
    det, at, tracked = np.zeros(2, bool), np.full(2, -1), np.zeros((2, 1), bool)
    T.detect_and_track(T.constants(task), z, np.arange(2), 0, pos, np.zeros(2), det, at, tracked)
    assert det.tolist() == [True, False]


def test_drawing_the_steps_never_changes_the_uniforms_even_for_one_episode() -> None:
    """A single episode's transposed draws are contiguous already: they must still be a copy."""
    for n in (1, 3):
        noise = T.draw_noise(np.random.default_rng(0), n, 20)
        u = noise.u
        assert ((0 < u) & (u < 1)).all()
        again = T.EpisodeNoise(u.copy())
        np.testing.assert_array_equal(again.steps, noise.steps)
        np.testing.assert_array_equal(again.u, u)
