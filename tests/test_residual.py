"""The residual extension of the kinematic model (``world.model.residual``): its terms act as their names say,
the one library serves the model and the diagnosis, and a ``model.yaml`` residual is input like any other."""

import numpy as np
import pytest

from anytime_learning.experiments.cli.commands import main
from anytime_learning.experiments.config.schema import ConfigError, build, parse_yaml
from anytime_learning.world import effects as E
from anytime_learning.world.model import KinematicModel
from anytime_learning.world.params import ModelParams
from anytime_learning.world.residual_terms import AgentResidual, PositionTerms, Residual, SpeedTerms, from_coefficients
from anytime_learning.world.rollout import Policy, rollout
from anytime_learning.world.task import TRACKER, draw_noise
from tests.conftest import Constant, replace


def play(normal, model: ModelParams, policy=None) -> dict:
    task = replace(normal.world.task, detection_p0=0.0)
    noise = draw_noise(np.random.default_rng(3), 60, task.steps)
    policy = policy or Constant(turn=np.deg2rad(30.0), speed=450.0)
    return rollout(KinematicModel(model), policy, task, normal.world.target, noise, trace=True).trace.arrays()


@pytest.mark.parametrize("ext", [E.Extensions(), E.Extensions(speed_lag=E.SpeedLag(0.8, 0.4))], ids=["plain", "lagged"])
def test_a_constant_world_frame_term_is_a_drift_of_the_body_as_a_current_is(normal, ext) -> None:
    drift = (-22.0, 17.0)
    as_current = play(normal, ModelParams(extensions=E.Extensions(**{**vars(ext), "current": E.Current(drift)})))
    both = AgentResidual(dx=PositionTerms(const=drift[0]), dy=PositionTerms(const=drift[1]))
    as_residual = play(normal, ModelParams(extensions=ext, residual=Residual(both, both)))
    for k in ("pos", "heading", "vel"):
        np.testing.assert_allclose(as_residual[k], as_current[k], rtol=1e-9, atol=1e-6, err_msg=k)


def test_a_speed_term_in_proportion_to_speed_is_a_loss_of_speed(normal) -> None:
    base = play(normal, ModelParams(), Constant(turn=0.0, speed=400.0))
    loss = Residual(AgentResidual(speed=SpeedTerms(v=-0.25)))
    a = play(normal, ModelParams(residual=loss), Constant(turn=0.0, speed=400.0))
    v = a["speed"][:, TRACKER]  # the plain model meets the command, then loses a quarter of the speed it started with
    np.testing.assert_allclose(v[1:], 400.0 - 0.25 * v[:-1], rtol=1e-9)
    np.testing.assert_allclose(a["speed"][1:, 1], base["speed"][1:, 1], rtol=1e-12)  # the target's own terms: none


class Speeds(Policy):
    """A policy that asks, at step t, for no turn and ``speeds[t]``: what a delayed command does is then plain."""

    def __init__(self, speeds: list[float]) -> None:
        self.speeds = speeds

    def reset(self, n: int) -> None:
        self.n, self.t = n, 0

    def act(self, obs) -> tuple[np.ndarray, np.ndarray]:
        v = self.speeds[min(self.t, len(self.speeds) - 1)]
        self.t += 1
        return np.zeros(self.n), np.full(self.n, v)


@pytest.mark.parametrize("lag", [1, 3, 7])
def test_a_lagged_command_term_is_the_command_that_many_steps_before(normal, lag: int) -> None:
    """Plain, the model meets each speed at once; less the command now and plus the one ``lag`` steps before, it
    meets each ``lag`` steps late, as a world with that actuation delay does (before the first, its own speed)."""
    asked = [100.0 + 25.0 * t for t in range(normal.world.task.steps)]
    late = Residual(AgentResidual(speed=SpeedTerms(v_cmd=-1.0, v_cmd_prev=1.0), lag=lag))
    a = play(normal, ModelParams(residual=late), Speeds(asked))
    delayed = play(normal, ModelParams(extensions=E.Extensions(actuation_delay=E.ActuationDelay(lag))), Speeds(asked))
    np.testing.assert_allclose(a["speed"][:, TRACKER], delayed["speed"][:, TRACKER], rtol=1e-9, atol=1e-9)
    met = a["speed"][lag + 1 :, TRACKER]
    np.testing.assert_allclose(met, np.broadcast_to(np.array(asked[: len(asked) - lag])[:, None], met.shape), rtol=1e-9)


def test_no_residual_leaves_the_model_as_it_was_to_the_bit(normal) -> None:
    ext = E.Extensions(speed_lag=E.SpeedLag(0.7, 0.3), lateral_slip=E.LateralSlip(0.2))
    a = play(normal, ModelParams(extensions=ext))
    b = play(normal, ModelParams(extensions=ext, residual=from_coefficients({})))
    for k in ("pos", "heading", "vel", "turn_rate"):
        np.testing.assert_array_equal(a[k], b[k])


BAD = {
    "unknown variable": ("residual: {tracker: {dz: {const: 1.0}}}", "residual.tracker.dz"),
    "unknown term": ("residual: {tracker: {dx: {wind: 1.0}}}", "residual.tracker.dx.wind"),
    "non-finite": ("residual: {target: {speed: {v: .nan}}}", "residual.target.speed.v"),
    "absurd": ("residual: {tracker: {heading: {v_turn: 1.0e6}}}", "residual.tracker.heading.v_turn"),
    "too many terms": ("residual: {tracker: {dx: {const: 1.0, vel: 0.1, lat: 0.2, cmd: 0.1}}}", "at most 3"),
    "not a mapping": ("residual: [1, 2]", "residual"),
    "lag below one": ("residual: {tracker: {lag: 0, speed: {v_cmd_prev: 0.5}}}", "residual.tracker.lag"),
    "lag too long": ("residual: {target: {lag: 11}}", "residual.target.lag"),
    "lag not whole": ("residual: {tracker: {lag: 2.5}}", "residual.tracker.lag"),
}


@pytest.mark.parametrize("lag", [0, 11, 2.0])
def test_a_lag_the_model_cannot_index_its_history_by_is_refused_in_code_too(lag) -> None:
    with pytest.raises(ValueError, match="lag"):
        AgentResidual(speed=SpeedTerms(v_cmd_prev=0.5), lag=lag)


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_residual_is_a_one_line_error_naming_the_key(case) -> None:
    text, key = BAD[case]
    with pytest.raises(ConfigError) as e:
        build(ModelParams, parse_yaml(text, "model.yaml"), "model.yaml")
    msg = str(e.value)
    assert "\n" not in msg and "model.yaml" in msg and key in msg, msg


def test_learn_takes_a_model_file_with_a_residual_and_refuses_a_bad_one(tmp_path, capsys) -> None:
    good = tmp_path / "model.yaml"
    good.write_text("extensions: {speed_lag: {tracker: 0.7, target: 0.3}}\n"
                    "residual: {tracker: {dx: {const: -12.0}, dy: {const: 8.0}}, target: {speed: {v: -0.05}}}\n")  # fmt: skip
    assert main(["learn", "--generations", "2", "--model", str(good), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("residual: {tracker: {dx: {const: 1.0, vel: 0.1, lat: 0.2, cmd: 0.1}}}\n")
    assert main(["learn", "--generations", "2", "--model", str(bad), "--out", str(tmp_path / "b"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "at most 3" in err[0], err
