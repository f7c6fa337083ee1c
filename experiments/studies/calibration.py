"""The calibrated model of ``anytime learn --model calibrate``, refitted on the learner's own strategies.

A model fitted to the default strategies' physics episodes is right where those strategies go. A strategy
learned on it goes where the model is wrong and gains there: on a heavy hull with a weak rudder the learned
strategies scored 0.70 on the model and 0.62 in physics. So, as the execution system's model monitor does in
the loop, the learner's best strategy plays physics episodes at generations ``first``, ``first x factor``, ...;
they join the log and the model is fitted again to all of it. Learning never sees those episodes: only the
model's parameters come from them.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from ...agents.rules import Strategy, from_dict, to_dict
from ...learning.samuel import Learner
from ...monitor.config import CalibrationConfig
from ...monitor.gap import replay
from ...monitor.replay import EpisodeLog
from ...monitor.verdict import Verdict
from ...world.errors import InputError
from ...world.params import ModelParams
from ...world.residual_terms import LAG, Residual
from ..config.scenario import Scenario
from ..config.schema import read_json
from ..runtime.files import write_json_atomic
from ..runtime.seeding import generator
from .diagnose import diagnose_log, diagnosis_strategies, final_model, log_physics, require_diagnosis_memory

REFIT_STREAM = 2  # the refits' physics episodes: generator(seed, "diagnosis", 2, generation)


def _ranges(pos: np.ndarray) -> np.ndarray:
    """(T+1, N) the distance between the agents, from positions (T+1, 2, N, 2)."""
    d = pos[:, 1] - pos[:, 0]
    return np.hypot(d[..., 0], d[..., 1])


def refit_due(generation: int, config: CalibrationConfig) -> bool:
    """Refits fall at ``first x factor^k`` generations.

    >>> [g for g in range(1, 2000) if refit_due(g, CalibrationConfig(100, 4))]
    [100, 400, 1600]
    >>> any(refit_due(g, CalibrationConfig(0, 4)) for g in range(1, 2000))
    False
    """
    first = config.refit_first
    if first <= 0 or generation < first or generation % first:
        return False
    q = generation // first
    while q % config.refit_factor == 0:
        q //= config.refit_factor
    return q == 1


class CalibrationError(InputError):
    """A refits file that this project did not write, or that does not fit the run."""


class Calibration:
    """The logged physics episodes, the strategies that played them and the model fitted to all of them."""

    def __init__(self, scenario: Scenario, episodes: int, seed: int, config: CalibrationConfig | None = None) -> None:
        self.scenario, self.episodes, self.seed = scenario, episodes, seed
        self.config = config or scenario.monitor.calibration
        self.base = scenario.world.model
        # privileged: the residual's check replays the learned strategies' episodes with their own draws, which a
        # deployment's record does not have (the diagnosis and the model monitor work from that record alone)
        self._diagnosis = dataclasses.replace(scenario.diagnosis, episodes=episodes, bootstrap=0, privileged=True)
        require_diagnosis_memory(scenario, episodes, "a calibration")
        self.strategies = diagnosis_strategies(self._diagnosis, seed)
        self._logs = [log_physics(scenario, self.strategies, episodes, seed)]
        self.refits: list[dict] = []
        self.played: list[tuple[int, int, Strategy]] = []  # (generation, learner seed, strategy)
        self.model, self.verdict, self.residual_kept, self.learned_replay = self._fit()

    def _fit(self) -> tuple[ModelParams, Verdict, bool, dict | None]:
        """The model fitted to everything logged, its verdict, whether it keeps the discovered residual, and the check
        that decided it (None: no learned strategy to check it on)."""
        r, ho = diagnose_log(self.scenario, self.base, EpisodeLog.concat(self._logs), self.strategies, self._diagnosis, self.seed)
        model, v = final_model(r, self.base), r["verdict"]
        kept, check = model.residual.any, None
        if self.played and model.residual.any:
            check = self.check_residual(model, ho)
            kept = check["with"]["range_error"] <= check["without"]["range_error"]
            if not kept:
                model = dataclasses.replace(model, residual=Residual())
        return model, v, kept, check

    def check_residual(self, model: ModelParams, ho: EpisodeLog) -> dict[str, dict[str, float]]:
        """The residual is chosen by its one-step closure; what matters is what the learner's strategies meet in
        the model over whole episodes. Replayed closed loop in the model (their own strategies, their own draws),
        the held-out episodes the learned strategies played must stay no further from the physics world's range
        between the agents, step by step, with the residual than without it, or it is left out. (The payoffs are
        recorded too, but are too coarse to decide: a model that loses the target everywhere predicts a weak
        strategy's payoffs well.)"""
        log = ho.subset(np.nonzero(ho.strategy >= len(self.strategies) - len(self.played))[0])  # appended last
        w = self.scenario.world
        true = _ranges(log.pos)
        check: dict[str, dict[str, float]] = {}
        for key, m in (("with", model), ("without", dataclasses.replace(model, residual=Residual()))):
            out = replay(log, self.strategies, w.task, w.target, m, self.scenario.learning.decision,
                         generator(self.seed, "diagnosis", 3), trace=True)  # fmt: skip
            check[key] = {"range_error": float(np.mean(np.abs(_ranges(out.trace.arrays()["pos"]) - true))),
                          "payoff_error": float(np.mean(np.abs(out.payoff - log.payoff)))}  # fmt: skip
        return check  # per step and episode, on the learned strategies' held-out episodes

    @property
    def logs(self) -> tuple[EpisodeLog, ...]:
        """The calibration's log, then one per refit."""
        return tuple(self._logs)

    def due(self, generation: int) -> bool:
        return refit_due(generation, self.config)

    def _due_before(self, before: int) -> list[int]:
        out, g = [], self.config.refit_first
        while 0 < g < before:
            out.append(g)
            g *= self.config.refit_factor
        return out

    def pending(self, generation: int) -> bool:
        """A refit is due at ``generation`` and has not been made."""
        return self.due(generation) and all(g != generation for g, _, _ in self.played)

    def refit(self, learner: Learner, adopt_episodes: int, seed: int) -> dict:
        """Play the learner's best strategy in physics, refit on everything logged, and hand the learner the
        new model. ``seed`` is the learner's: each learner's refits play episodes of their own. Returns the
        refit's record."""
        learner.extract_hypothesis()
        best = learner.keep_best(adopt_episodes).strategy.copy()
        return self._add(learner.state.generation, seed, best, learner)

    def _add(self, generation: int, seed: int, strategy: Strategy, learner: Learner | None) -> dict:
        t0 = time.perf_counter()
        require_diagnosis_memory(self.scenario, sum(lg.n for lg in self._logs) + self.episodes, "a refit")
        strategy.name = f"learned-{generation}"
        self.strategies.append(strategy)
        self.played.append((generation, seed, strategy))
        log = log_physics(self.scenario, [strategy], self.episodes, self.seed, (REFIT_STREAM, seed, generation))
        self._logs.append(dataclasses.replace(log, strategy=np.full(log.n, len(self.strategies) - 1)))
        self.model, self.verdict, self.residual_kept, self.learned_replay = self._fit()
        if learner is not None:
            learner.use_model(self.model)
        v = self.verdict
        kept = self.residual_kept
        rec = {"generation": generation, "episodes": int(sum(lg.n for lg in self._logs)), "effects": v.effects,
               "residual_terms": sum(len(t) for k, t in v.residual.items() if not k.endswith("." + LAG)) if kept else 0,
               "one_step_rms_after": v.one_step_rms_after, "explained": v.explained,
               "residual_kept": kept, "learned_replay": self.learned_replay,
               "wall_s": time.perf_counter() - t0}  # fmt: skip
        self.refits.append(rec)
        return rec

    def info(self) -> dict:
        v = self.verdict
        return {"model": "calibrate", "effects": v.model_params, "residual": v.residual if self.residual_kept else {},
                "explained": v.explained, "calibration_episodes": self.episodes, "refits": self.refits}  # fmt: skip

    def save(self, path: Path, tag: str) -> None:
        """The strategies the refits played, so that a resumed run refits the same model; ``tag`` names the run
        (its configuration and seed), as the learner's state does."""
        write_json_atomic(path, {"kind": "anytime-refits", "tag": tag, "episodes": self.episodes, "seed": self.seed,
                                 "played": [{"generation": g, "learner_seed": k, "strategy": to_dict(s)}
                                            for g, k, s in self.played]})  # fmt: skip

    def restore(self, path: Path, before: int, seed: int, tag: str) -> None:
        """Replay a saved run's refits made before generation ``before``, that of the resumed state (a state is
        saved before the refit of its own generation, which is made again). The episodes come out the same."""
        if not path.exists():
            first = self.config.refit_first
            if 0 < first < before:
                raise CalibrationError(f"{path}: missing, and the state to resume is past the refit at generation "
                                       f"{first} (keep the folder's files together, or start without --resume)")  # fmt: skip
            return
        data = read_json(path)
        if not isinstance(data, dict) or data.get("kind") != "anytime-refits" or not isinstance(data.get("played"), list):
            raise CalibrationError(f"{path}: not a refits file of this project (kind: anytime-refits)")
        if data.get("tag") != tag:
            raise CalibrationError(f"{path}: tag: the refits of another run (another scenario or seed); this run's is "
                                   f"{tag} (keep the folder's files together)")  # fmt: skip
        if data.get("episodes") != self.episodes or data.get("seed") != self.seed:
            raise CalibrationError(f"{path}: episodes, seed: saved {data.get('episodes')}, {data.get('seed')}; this "
                                   f"run {self.episodes}, {self.seed} (resume with the same --calibration-episodes "
                                   "and seed)")  # fmt: skip
        entries: list[tuple[int, int, Strategy]] = []
        for k, p in enumerate(data["played"]):  # every entry checked before any is replayed
            g = p.get("generation") if isinstance(p, dict) else None
            ok = isinstance(g, int) and not isinstance(g, bool) and self.due(g) and (not entries or g > entries[-1][0])
            if not ok:
                raise CalibrationError(f"{path}: played[{k}].generation: {g!r} is not this run's next refit")
            if p.get("learner_seed") != seed or isinstance(p.get("learner_seed"), bool):
                raise CalibrationError(f"{path}: played[{k}].learner_seed: {p.get('learner_seed')!r}; this run's is {seed}")
            entries.append((g, seed, from_dict(p.get("strategy"), f"{path}: played[{k}].strategy")))
        made, due = [g for g, _, _ in entries if g < before], self._due_before(before)
        if made != due:
            raise CalibrationError(f"{path}: played: refits at {made or 'no generation'}; a state at generation "
                                   f"{before} comes after refits at {due} (keep the folder's files together)")  # fmt: skip
        for g, seed, strategy in entries:
            if g < before:
                self._add(g, seed, strategy, None)
