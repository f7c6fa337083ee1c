"""The ``anytime`` command.

Each command imports the modules it runs when it is called, not before: the studies pull in
matplotlib, Rerun and scipy (about 3 s on a cold start), and ``anytime --help`` or a mistyped
flag should answer at once.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from ...world.errors import InputError
from ..config.conditions import CONDITIONS
from ..config.schema import ConfigError, read_yaml, short
from ..runtime.files import claim, dumps, require_memory, results_folder
from ..runtime.owner import calibration_episodes, file_key, learn_owner, model_key, owner, place_key, require_file_or_name

if TYPE_CHECKING:
    from ...agents.rules import Strategy

WORLDS = ("physics", "model")


def load_strategy(path: str) -> Strategy:
    """A strategy file, read through the one boundary for user files."""
    from ...agents import rules

    return rules.from_dict(read_yaml(Path(path)), path)


def _strategies(spec: str, episodes: int, seed: int) -> tuple[list[Strategy], bool]:
    """``default`` (all), ``default:NAME``, ``random`` (a fresh one per episode) or a YAML file."""
    from ...agents.defaults import default_strategies, random_strategy
    from ..runtime.seeding import generator

    if spec == "random":
        require_memory(episodes * 12_000.0, f"--episodes {episodes:,} random strategies")  # rules, tables, draws
        rng = generator(seed, "strategies")
        return [random_strategy(rng) for _ in range(episodes)], True
    if spec == "default" or spec.startswith("default:"):
        ds = default_strategies()
        if spec == "default":
            return ds, False
        name = spec.split(":", 1)[1]
        chosen = [d for d in ds if d.name == name]
        if not chosen:
            raise ConfigError(f"--strategy: {name!r} is not a default strategy; allowed: {', '.join(d.name for d in ds)}")
        return chosen, False
    require_file_or_name("--strategy", spec, "default, default:NAME, random or FILE.yaml")
    return [load_strategy(spec)], False


def cmd_evaluate(a: argparse.Namespace) -> int:
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..runtime import evaluate as ev  # lazy: see the module's docstring

    if a.record_episodes is not None and not a.record:
        raise ConfigError("--record-episodes: records nothing without --record OUT.rrd; allowed: both, or neither")
    if a.record and (held := results_folder(Path(a.record))) is not None:
        raise ConfigError(f"--record: {a.record} lies in {held}, which holds a command's results; allowed: a file "
                          "outside results folders")  # fmt: skip
    scenario = sc.load(a.scenario)
    episodes = a.episodes or scenario.evaluation.episodes
    seed = scenario.seed if a.seed is None else a.seed
    strategies, one_each = _strategies(a.strategy, episodes, seed)
    result = ev.evaluate(strategies, scenario, a.world, episodes, seed, one_per_episode=one_each)
    if a.record:
        ev.record(
            Path(a.record),
            strategies,
            scenario,
            world=a.world,
            episodes=min(10 if a.record_episodes is None else a.record_episodes, episodes),
            seed=seed,
            one_per_episode=one_each,
        )
    per = [] if one_each else result.per_strategy()  # a random strategy per episode: only the mean
    out = {
        "scenario": str(sc.resolve(a.scenario)),
        "world": a.world,
        "strategy": a.strategy,
        "episodes": episodes,
        "seed": seed,
        "mean_payoff": result.mean,
        "stderr": result.stderr,
        "strategies": [{"name": s.name, "mean_payoff": m, "stderr": e} for s, (m, e) in zip(strategies, per, strict=False)],
    }
    if a.json:
        print(dumps(out))
    else:
        print(f"{a.strategy} in the {a.world} world, {episodes} episodes, seed {seed}:")
        for s in out["strategies"]:
            print(f"  {s['name']:<14} {s['mean_payoff']:.3f} +- {s['stderr']:.3f}")
        print(f"  {'mean':<14} {out['mean_payoff']:.3f} +- {out['stderr']:.3f}")
        if a.record:
            print(f"recording: {a.record}")
    return 0


def cmd_learn(a: argparse.Namespace) -> int:
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..studies.learn import learn, with_model  # lazy: see the module's docstring

    scenario = sc.load(a.scenario)
    seed = scenario.seed if a.seed is None else a.seed
    out = Path(a.out) if a.out else None
    t0 = time.perf_counter()
    who = learn_owner(scenario, seed, a.model, a.calibration_episodes)
    with claim(out, a.force, who) if out else contextlib.nullcontext(), _in_file(sc.resolve(a.scenario)):
        scenario, model_info, calibration = with_model(scenario, a.model, a.calibration_episodes, seed)
        r = learn(scenario, a.generations, seed, out, resume=a.resume, checkpoint_every=a.checkpoint_every,
                  progress=not a.quiet, info={"learned_on": model_info}, threads=a.threads,
                  calibration=calibration)  # fmt: skip
        model_info = calibration.info() if calibration else model_info
    h = r.learner.state.best or r.learner.state.hypothesis
    res = {
        "generations": r.learner.state.generation,
        "seed": seed,
        "model_score": r.model_score,
        "physics_score": r.physics_score,
        "gap": r.model_score - r.physics_score,
        "hypothesis_score": h.score if h else None,
        "rules": len(h.strategy) if h else None,
        "wall_s": time.perf_counter() - t0,  # the calibration included
        "learn_s": r.wall_s,
        "learned_on": model_info,
        "out": str(out) if out else None,
    }
    if a.json:
        print(dumps(res))
    else:
        print(f"after {res['generations']} generations on the {_learned_on(model_info)}: model {r.model_score:.3f}, "
              f"physics {r.physics_score:.3f} (1000 episodes each), {res['rules']} rules, {res['wall_s']:.1f} s")  # fmt: skip
    return 0


def _learned_on(info: dict) -> str:
    """The model in words; a calibration that fitted nothing leaves the plain model, and says so."""
    if info["model"] != "calibrate":
        return f"{info['model']} model"
    if not info["effects"]:
        return f"plain model (calibration on {info['calibration_episodes']} episodes fitted nothing)"
    return "calibrated model"


def cmd_study_learning(a: argparse.Namespace) -> int:
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..studies import learning as ls  # lazy: see the module's docstring
    from ..studies.learn import with_model

    scenario = sc.load(a.scenario)
    try:
        gens = [int(g) for g in a.generations.split(",")]
    except ValueError:
        raise ConfigError(f"--generations: {a.generations!r}; allowed: N or N1,N2,... (positive integers)") from None
    if not gens or min(gens) < 1:
        raise ConfigError(f"--generations: {a.generations!r}; allowed: N or N1,N2,... (positive integers)")
    if len(gens) > 1 and a.kind not in ("curve", "ceiling"):
        raise ConfigError(f"--generations: {a.generations!r}: {a.kind} learns for one number of generations; allowed: N")
    if any(b <= g for g, b in zip(gens, gens[1:], strict=False)):  # each checkpoint after the one before it
        raise ConfigError(f"--generations: {a.generations!r}; allowed: N1,N2,... in increasing order, each once")
    # held for the whole study, as the other commands hold theirs: a second study on the same --out stops at once
    who = owner("study-learning", scenario, kind=a.kind, seeds=a.seeds, generations=gens, model=model_key(a.model),
                calibration_episodes=calibration_episodes(a.model, a.calibration_episodes))  # fmt: skip
    with claim(Path(a.out), a.force, who) if a.out else contextlib.nullcontext():
        scenario, model_info, calibration = with_model(scenario, a.model, a.calibration_episodes, scenario.seed)
        if a.kind == "curve":
            res = ls.curve_study(scenario, a.seeds, gens, a.workers, calibration)
        elif a.kind == "ceiling":
            res = ls.ceiling_study(scenario, a.seeds, gens, a.workers, calibration)
        elif a.kind == "ablation":
            res = ls.ablation_study(scenario, a.seeds, gens[0], a.workers)
        else:
            res = ls.specialisation_study(scenario, a.seeds, gens[0], a.workers)
        res["learned_on"] = {k: v for k, v in model_info.items() if k != "refits"}  # each seed's are under "refits"
        ls.write(Path(a.out) if a.out else None, a.kind, res)
    print(dumps(res, indent=1))
    return 0


def cmd_study_diagnosis(a: argparse.Namespace) -> int:
    import json

    from ..runtime.files import write_json_atomic, write_text_atomic
    from ..studies.diagnosis_matrix import MATRICES, run, summary

    kinds = [k.strip() for k in a.matrices.split(",")]
    bad = [k for k in kinds if k not in MATRICES] or [k for i, k in enumerate(kinds) if k in kinds[:i]]
    if bad or not kinds:
        raise ConfigError(f"--matrices: {','.join(bad)[:60]!r}; allowed: each of {', '.join(MATRICES)} at most once")
    from ...monitor.config import ObservationConfig
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..config.schema import build, to_dict

    given = {k: v for k, v in (("position_sd", a.position_sd), ("heading_sd_deg", a.heading_sd_deg),
                               ("dropout", a.dropout), ("pose_every", a.pose_every)) if v is not None}  # fmt: skip
    if a.privileged and given:
        flag = next(iter(given)).replace("_", "-")
        raise ConfigError(f"--privileged: the simulator's whole log has no pose tracker; drop --{flag}")
    normal = sc.load("normal")  # the matrices diagnose the normal scenario's world, through its pose tracker
    observation = None
    if not a.privileged:
        try:
            observation = build(ObservationConfig, {**to_dict(normal.monitor.observation), **given}, "study-diagnosis")
        except ConfigError as e:  # name the flag the value came from
            key, _, why = str(e).removeprefix("study-diagnosis: ").partition(": ")
            raise ConfigError(f"--{key.replace('_', '-')}: {why}") from None
        if observation.pose_every > normal.world.task.steps:
            raise ConfigError(f"--pose-every: {observation.pose_every} is more than an episode's {normal.world.task.steps} "
                              "steps; allowed: 1 to the episode's steps")  # fmt: skip
    out = Path(a.out)
    who = owner("study-diagnosis", matrices=kinds, privileged=a.privileged, observation=given or None)
    with claim(out, a.force, who):
        result = {}
        for k in kinds:
            rows = run(k, a.workers, observation)
            write_text_atomic(out / f"{k}.jsonl", "".join(json.dumps(r) + "\n" for r in rows))
            result[k] = summary(k, rows)
            print(f"{k}: {json.dumps(result[k])}", flush=True)
        write_json_atomic(out / "summary.json", result)
    return 0


def cmd_run(a: argparse.Namespace) -> int:
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..studies.lesion import quick, run_study  # lazy: see the module's docstring

    scenario = sc.load(a.scenario)
    ac = sc.require_anytime(scenario, a.scenario)
    if a.conditions is not None:
        conds = tuple(c.strip() for c in a.conditions.split(","))
        bad = [c for c in conds if c not in CONDITIONS] or ([] if len(set(conds)) == len(conds) else [conds[0]])
        if bad or not conds:
            raise ConfigError(f"--conditions: {bad[0] if bad else ''!r} is not allowed; allowed: each of "
                              f"{', '.join(CONDITIONS)} at most once, comma-separated")  # fmt: skip
        scenario = dataclasses.replace(scenario, anytime=dataclasses.replace(ac, conditions=conds))
        sc.check_model_monitor(scenario, sc.resolve(a.scenario))
    if a.scheduler is not None:
        _check_scheduler(a.scheduler, a.executor)
    if a.quick:
        scenario = quick(scenario)
    who = owner("run", scenario)  # before --no-record: recordings or none, the same results; seeds may be added
    if a.no_record:
        scenario = dataclasses.replace(scenario, anytime=dataclasses.replace(scenario.anytime, record=False))
    out = Path(a.out)
    with claim(out, a.force, who):
        res = run_study(scenario, out, seeds=a.seeds, workers=a.workers, executor=a.executor, scheduler=a.scheduler,
                        threads=a.threads)  # fmt: skip
    blocks = res["blocks"]
    parts = []
    for pair in blocks[0]["p_values"] if blocks else []:
        a_, z_ = pair.split(" vs ")
        ahead = sum(1 for b in blocks if b[a_]["mean"] > b[z_]["mean"])
        sig = sum(1 for b in blocks if b["p_values"][pair] is not None and b["p_values"][pair] < 0.05 and
                  b[a_]["mean"] > b[z_]["mean"])  # fmt: skip
        parts.append(f"{a_} ahead of {z_} in {ahead} (p < 0.05 in {sig})")
    print(f"{len(blocks)} blocks: {'; '.join(parts) or 'one condition'}; wall {res['wall_s']:.1f} s; results in {out}")
    return 0


def cmd_diagnose(a: argparse.Namespace) -> int:
    from ...monitor.diagnosis import CANDIDATES  # lazy: see the module's docstring
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..studies.diagnose import load_model, residual_widens, run_diagnosis, verdict_line, write_outputs

    scenario = sc.load(a.scenario)
    if a.privileged:
        scenario = dataclasses.replace(scenario, diagnosis=dataclasses.replace(scenario.diagnosis, privileged=True))
    model = load_model(a.model)
    if a.candidates is not None and not a.candidates.strip():
        raise ConfigError(f"--candidates: empty; allowed: comma-separated, from {', '.join(CANDIDATES)}")
    cands = tuple(c.strip() for c in a.candidates.split(",")) if a.candidates else scenario.diagnosis.candidates
    bad = [c for c in cands if c not in CANDIDATES]
    if bad:
        raise ConfigError(f"--candidates: {bad[0]!r} is not an effect; allowed: {', '.join(CANDIDATES)}")
    if twice := next((c for k, c in enumerate(cands) if c in cands[:k]), None):  # it would count twice in the tests
        raise ConfigError(f"--candidates: {twice!r} is listed twice; allowed: each of {', '.join(CANDIDATES)} at most once")
    seed = scenario.seed if a.seed is None else a.seed
    extra = [load_strategy(f) for f in a.strategy]
    who = owner("diagnose", scenario, model=file_key(a.model), candidates=list(cands) if a.candidates else None,
                episodes=a.episodes, seed=seed, strategies=[file_key(f) for f in a.strategy] or None)  # fmt: skip
    with claim(Path(a.out), a.force, who) if a.out else contextlib.nullcontext():
        with _in_file(sc.resolve(a.scenario)):
            result, log, _ = run_diagnosis(scenario, model, a.episodes, seed, cands if a.candidates else None, extra)
        if a.out:
            write_outputs(Path(a.out), result, log, scenario, model)
    v = result["verdict"]
    if a.json:
        print(dumps({"mode": result["mode"], "verdict": v, "where": result["where"][:10],
                     "candidates": result["candidates"], "inseparable": result["inseparable"],
                     "wall_s": result["wall_s"]}))  # fmt: skip
    else:
        top = result["where"][0]
        print(f"{result['mode']}: gap {verdict_line(v)}; held-out closure {v.closure:.0%}, one-step RMS "
              f"{v.one_step_rms_before:.1f} -> {v.one_step_rms_after:.1f}, task gap {v.task_gap_before:.3f} -> "
              f"{v.task_gap_after:.3f}; "
              f"largest cell {top['variable']} / {top['situation']} ({top['share']:.0%})"
              + (f"; with the discovered residual, RMS {v.one_step_rms_residual:.1f} ({v.residual_closure:.0%} of "
                 f"what lay above the floor), task gap {v.task_gap_residual:.3f}" if v.residual else "")
              + (" (wider: model.yaml leaves the residual out)" if a.out and residual_widens(v) else "")
              + f"; {result['wall_s']:.1f} s")  # fmt: skip
    return 0


def cmd_bench(a: argparse.Namespace) -> int:
    from ..config import scenario as sc  # lazy: see the module's docstring
    from ..studies.bench import bench, diagnosis_seconds, study_seconds  # lazy: see the module's docstring
    from ..studies.detectors import detector_benchmark

    given = [f for f, on in (("--scale", a.scale), ("--monitor", a.monitor), ("--study", a.study),
                             ("--diagnosis", a.diagnosis)) if on]  # fmt: skip
    if len(given) > 1 and ({"--scale", "--monitor"} & set(given)):  # each of these is a benchmark of its own
        raise ConfigError(f"{given[0]} and {given[1]}: allowed: --scale alone, --monitor alone, or the default bench "
                          "with --study and --diagnosis")  # fmt: skip
    if a.streams is not None and not a.monitor:
        raise ConfigError("--streams: only with --monitor (the detectors' streams)")
    if a.scale:
        from ..studies.scale import markdown, scale

        res = scale(progress=not a.json)
        print(dumps(res) if a.json else markdown(res), end="" if not a.json else "\n")
        return 0
    out = detector_benchmark(a.streams or 20) if a.monitor else bench(sc.load(a.scenario))
    if a.study:
        out["study_s"] = study_seconds(sc.load("table1"))
    if a.diagnosis:
        out.update(diagnosis_seconds(sc.load(a.scenario)))
    if a.json:
        print(dumps(out))
    else:
        rows = out.get("detectors") if a.monitor else None
        if rows:
            print(f"{out['streams']} streams of {out['samples_per_stream']:.0f} samples (Table 1 schedule)")
            print(f"{'detector':<12} {'median delay':>12} {'p90':>6} {'missed':>7} {'false/1000':>10} {'restarts/change':>15}")
            for k, v in rows.items():
                print(f"{k:<12} {v['median_delay']!s:>12} {v['p90_delay']!s:>6} {v['missed']:>7} "
                      f"{v['false_per_1000_settled']:>10.2f} {v['restarts_per_change']:>15.2f}")  # fmt: skip
        else:
            for k, v in out.items():
                print(f"{k:<28} {v:,.4g}" if isinstance(v, float) else f"{k:<28} {v}")
    return 0


class _Parser(argparse.ArgumentParser):
    """Argument errors in one line (no usage block), exit code 2, like every other bad input."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message[:300]} (see {self.prog.split()[0]} --help)", file=sys.stderr)
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    """The ``anytime`` command line: one sub-parser per command, in the order ``--help`` lists them."""
    p = _Parser(prog="anytime", description="Anytime learning with SAMUEL in a Pymunk world.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _evaluate_parser(sub.add_parser("evaluate", help="score a strategy in the physics world or the model"))
    _run_parser(sub.add_parser("run", help="the lesion study: anytime vs baseline (default: table1.yaml)"))
    _learn_parser(sub.add_parser("learn", help="run SAMUEL on the kinematic model"))
    _study_learning_parser(
        sub.add_parser(
            "study-learning",
            help="learner studies over seeds: curve, ablation, specialisation, ceiling (on the model and in physics)",
        )
    )
    _study_diagnosis_parser(sub.add_parser("study-diagnosis", help="the diagnosis's blind, control, withheld and pair matrices"))
    _diagnose_parser(sub.add_parser("diagnose", help="where the sim-to-real gap lies, which effect causes it, how far it shrinks"))
    _bench_parser(sub.add_parser("bench", help="throughput of strategy evaluation"))
    _peer_parser(sub.add_parser("peer", help="PPO (Stable-Baselines3) against SAMUEL on the same budget, scored in both worlds"))
    _compare_parser(sub.add_parser("compare", help="one condition of two studies side by side, segment by segment"))
    _screenshot_parser(sub.add_parser("screenshot", help="a PNG of a recording in the Rerun web viewer (headless Chromium)"))
    return p


def _writes(p: argparse.ArgumentParser, out: str | None, doc: str | None = None) -> None:
    """``--out`` and ``--force``: every command that writes a folder claims it the same way (``files.claim``)."""
    p.add_argument("--out", type=_folder, default=out, help=doc)
    p.add_argument("--force", action="store_true", help="write into --out even if it holds files this project did "
                   "not write, or the results of another command or of other settings")  # fmt: skip


@contextlib.contextmanager
def _in_file(path: object) -> Iterator[None]:
    """A refusal that names a scenario key (``world.``, ``monitor.``, ...) but not its file gets the file."""
    try:
        yield
    except ConfigError:
        raise
    except InputError as e:
        if str(e).startswith(("world.", "monitor.", "learning.", "diagnosis.", "anytime.")):
            raise ConfigError(f"{path}: {e}") from None
        raise


def _folder(s: str) -> str:
    if not s.strip():
        raise argparse.ArgumentTypeError("an empty folder name; allowed: a path")
    return s


def _evaluate_parser(p: argparse.ArgumentParser) -> None:
    """The ``evaluate`` sub-command's arguments."""
    p.add_argument("--strategy", default="default", help="FILE.yaml, default, default:NAME or random")
    p.add_argument("--scenario", default="normal", help="scenario YAML (or the name of a shipped one)")
    p.add_argument("--world", choices=WORLDS, default="physics")
    p.add_argument("--episodes", type=_positive, default=None)
    p.add_argument("--seed", type=_nonneg, default=None)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--record", metavar="OUT.rrd", help="write a Rerun recording of the first episodes")
    p.add_argument("--record-episodes", type=_positive, default=None, help="how many to record (default 10)")
    p.set_defaults(fn=cmd_evaluate)


def _run_parser(p: argparse.ArgumentParser) -> None:
    """The ``run`` sub-command's arguments."""
    p.add_argument("scenario", nargs="?", default="table1")
    _writes(p, "out/table1")
    p.add_argument("--seeds", type=_positive, default=None, help="default: the scenario's anytime.seeds")
    p.add_argument("--workers", type=_positive, default=2)
    p.add_argument(
        "--threads",
        type=_threads,
        default=1,
        help="threads per run for the learner's model episodes (same results): for fewer runs than cores",
    )
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", default=None, help="address of a Dask scheduler (with --executor dask)")
    p.add_argument("--quick", action="store_true", help="a small preset for smoke tests")
    p.add_argument("--no-record", action="store_true", help="no Rerun recordings")
    p.add_argument("--conditions", default=None, help=f"comma-separated, from {', '.join(CONDITIONS)} (default: the scenario's)")
    p.set_defaults(fn=cmd_run)


def _learn_parser(p: argparse.ArgumentParser) -> None:
    """The ``learn`` sub-command's arguments."""
    p.add_argument("--scenario", default="normal")
    p.add_argument("--generations", type=_positive, default=100)
    p.add_argument("--seed", type=_nonneg, default=None)
    _writes(p, None, "folder for best.yaml, curve.csv, learn.json, learn.rrd, state.npz")
    p.add_argument("--resume", action="store_true", help="continue from OUT/state.npz if it exists")
    p.add_argument("--checkpoint-every", type=_nonneg, default=10, help="save the state every K generations")
    p.add_argument("--model", default="calibrate", help="calibrate (fit the scenario's model to logged physics "
                   "episodes first), plain (the scenario's model as it is) or MODEL.yaml")  # fmt: skip
    p.add_argument("--calibration-episodes", type=_positive, default=None,
                   help="physics episodes logged to calibrate (default: as many as the model monitor's calibration)")  # fmt: skip
    p.add_argument("--threads", type=_threads, default=1, help="threads that play the model's episodes (same results)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(fn=cmd_learn)


def _study_learning_parser(p: argparse.ArgumentParser) -> None:
    """The ``study-learning`` sub-command's arguments."""
    p.add_argument("kind", choices=("curve", "ablation", "specialisation", "ceiling"))
    p.add_argument("--scenario", default="normal")
    p.add_argument("--seeds", type=_positive, default=5)
    p.add_argument("--generations", default="100", help="N, or N1,N2,... for curve and ceiling")
    p.add_argument("--workers", type=_positive, default=2)
    _writes(p, None)
    p.add_argument("--model", default="calibrate", help="calibrate, plain or MODEL.yaml (as for learn)")
    p.add_argument("--calibration-episodes", type=_positive, default=None, help="as for learn")
    p.set_defaults(fn=cmd_study_learning)


def _study_diagnosis_parser(p: argparse.ArgumentParser) -> None:
    """The ``study-diagnosis`` sub-command's arguments."""
    p.add_argument("--matrices", default="blind,controls,withheld,pairs", help="comma-separated")
    p.add_argument("--workers", type=_positive, default=2)
    p.add_argument("--privileged", action="store_true", help="diagnose the simulator's whole log, not a deployment's record")
    p.add_argument(
        "--position-sd", type=_nonneg_float, default=None, help="the pose tracker's position noise (default: monitor.observation's)"
    )
    p.add_argument("--heading-sd-deg", type=_nonneg_float, default=None)
    p.add_argument("--dropout", type=_nonneg_float, default=None, help="chance a pose is missing, at most 0.9")
    p.add_argument("--pose-every", type=lambda s: _whole(s, 1, 100), default=None,
                   help="a pose every this many decision steps (at most an episode's steps)")  # fmt: skip
    _writes(p, "out/diagnosis-matrix")
    p.set_defaults(fn=cmd_study_diagnosis)


def _diagnose_parser(p: argparse.ArgumentParser) -> None:
    """The ``diagnose`` sub-command's arguments."""
    p.add_argument("scenario", help="its world.physics configures the physics world that is logged")
    p.add_argument("--model", default=None, help="MODEL.yaml (world.model form) to diagnose; default: plain")
    p.add_argument("--candidates", default=None, help="comma-separated effects (default: the whole catalogue)")
    p.add_argument("--episodes", type=lambda s: _whole(s, 8, 100_000), default=None,
                   help="default: the scenario's diagnosis.episodes (8 to 100,000)")  # fmt: skip
    p.add_argument("--seed", type=_nonneg, default=None)
    p.add_argument("--strategy", action="append", default=[], help="also log this strategy file (repeatable)")
    p.add_argument(
        "--privileged",
        action="store_true",
        help="diagnose the simulator's whole log (true states, the "
        "target's commands, the episodes' draws), not what a deployment records (diagnosis.privileged)",
    )
    _writes(p, None)
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_diagnose)


def _bench_parser(p: argparse.ArgumentParser) -> None:
    """The ``bench`` sub-command's arguments."""
    p.add_argument("--scenario", default="normal")
    p.add_argument("--monitor", action="store_true", help="the speed monitor's detectors against river's, on Table 1 streams")
    p.add_argument("--streams", type=_positive, default=None, help="with --monitor: how many streams (default 20)")
    p.add_argument("--study", action="store_true", help="also time the --quick Table 1 study (study_s, about a minute)")
    p.add_argument("--diagnosis", action="store_true", help="also time the scenario's diagnosis of the plain model "
                   "(diagnosis_s: median of 5 after a warm-up, about a minute and a half)")  # fmt: skip
    p.add_argument("--scale", action="store_true", help="wall time and peak memory against seeds, workers, population, "
                   "episodes, rules and physics batch (about 20 minutes; each in a fresh process)")  # fmt: skip
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_bench)


def _peer_parser(p: argparse.ArgumentParser) -> None:
    """The ``peer`` sub-command's arguments."""
    p.add_argument("--scenario", default="normal")
    p.add_argument("--budget-s", type=float, default=300.0, help="learning seconds for each of PPO and SAMUEL")
    p.add_argument("--envs", type=lambda s: _whole(s, 1, 100_000), default=64)
    p.add_argument("--algo", choices=("ppo",), default="ppo", help="the peer learner (SAMUEL always runs beside it)")
    p.add_argument("--eval-every-s", type=float, default=5.0, help="learning seconds between scorings")
    p.add_argument("--recover-s", type=float, default=60.0, help="seconds of each learner's recovery after the move (0: none)")
    p.add_argument("--move-to", default="450,10", help="MEAN,SD of the target's speed after the budget")
    p.add_argument("--threads", type=_threads, default=1, help="threads for each learner: PPO's torch, SAMUEL's playout")
    p.add_argument("--model", default="calibrate", help="the model both learn on: calibrate (its seconds count in "
                                                        "each budget), plain or MODEL.yaml (as for learn); physics: both "
                                                        "practise in the physics world itself (a ceiling)")  # fmt: skip
    p.add_argument("--seed", type=_nonneg, default=0)
    _writes(p, "out/peer")
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_peer)


def _compare_parser(p: argparse.ArgumentParser) -> None:
    """The ``compare`` sub-command's arguments."""
    p.add_argument("a", help="a study's --out folder (or its results.json)")
    p.add_argument("b", help="another study's, with the same schedule and blocks")
    p.add_argument("--condition", choices=CONDITIONS, default="anytime")
    p.add_argument("--labels", default="a,b", help="two names for the studies, comma-separated")
    p.add_argument("--tolerance", type=_tolerance, default=0.05, help="recovered: within this of the level before a change")
    _writes(p, None, "write the table (compare.md) and compare.json into this folder")
    p.add_argument("--json", action="store_true")
    p.set_defaults(fn=cmd_compare)


def _screenshot_parser(p: argparse.ArgumentParser) -> None:
    """The ``screenshot`` sub-command's arguments."""
    p.add_argument("recording", help="FILE.rrd")
    p.add_argument("png", help="OUT.png")
    p.add_argument("--width", type=lambda s: _whole(s, 200, 8000), default=1800)
    p.add_argument("--height", type=lambda s: _whole(s, 200, 8000), default=1000)
    p.add_argument("--settle", type=_settle, default=20.0, help="seconds to let the viewer load and draw (0 to 600)")
    p.set_defaults(fn=cmd_screenshot)


def cmd_peer(a: argparse.Namespace) -> int:
    import importlib.util
    import json
    import math

    from ..config import scenario as sc  # lazy: see the module's docstring

    for mod in ("gymnasium", "stable_baselines3", "torch"):
        if importlib.util.find_spec(mod) is None:
            print(f"anytime peer: {mod} is not installed; install the rl extra: pip install '.[rl]'", file=sys.stderr)
            return 2
    for flag, v in (("--budget-s", a.budget_s), ("--eval-every-s", a.eval_every_s)):
        if not math.isfinite(v) or not 0 < v <= 86_400:
            raise ConfigError(f"{flag} {v}: out of range; allowed: more than 0 to 86,400 seconds")
    from ...world.params import TargetSpeed
    from ..peer.ppo import PeerConfig
    from ..peer.race import race
    from ..peer.report import write

    if not math.isfinite(a.recover_s) or not 0 <= a.recover_s <= 86_400:
        raise ConfigError(f"--recover-s {a.recover_s}: out of range; allowed: 0 (no recovery) to 86,400 seconds")
    move = _pair(a.move_to, "--move-to")
    scenario = sc.load(a.scenario)
    if a.model not in ("calibrate", "plain", "physics"):
        from ..studies.diagnose import load_model

        require_file_or_name("--model", a.model, "calibrate, plain, physics or MODEL.yaml")
        load_model(a.model)  # a bad model file is refused before --out is claimed
    out = Path(a.out)
    config = PeerConfig(budget_s=a.budget_s, num_envs=a.envs, batch_size=min(PeerConfig.batch_size, a.envs * PeerConfig.n_steps),
                        eval_every_s=a.eval_every_s, torch_threads=a.threads)  # fmt: skip
    say = None if a.json else (lambda line: print(f"peer: {line}", flush=True))
    who = owner("peer", scenario, algo=a.algo, model=model_key(a.model), seed=a.seed, budget_s=a.budget_s,
                recover_s=a.recover_s, move_to=list(move), eval_every_s=a.eval_every_s, envs=a.envs)  # fmt: skip
    with claim(out, a.force, who):
        result = race(scenario, config, a.seed, a.recover_s, TargetSpeed(*move), say, a.model)
        write(out, result, scenario)
    brief = {k: {"final": result[k]["final"], "time_to": result[k]["time_to"]} for k in ("ppo", "samuel")}
    if "recovery" in result:
        brief["recovery"] = {k: {f: result["recovery"][k][f] for f in ("at_change", "recovered_s", "final")}
                             for k in ("ppo", "samuel")}  # fmt: skip
    if a.json:
        print(json.dumps({"seed": result["seed"], "budget_s": result["budget_s"], **brief, "wall_s": result["wall_s"]}))
    else:
        for k, name in (("ppo", "PPO"), ("samuel", "SAMUEL")):
            f, tt = result[k]["final"], result[k]["time_to"]
            reach = ", ".join(f"{lv} at {'-' if s is None else f'{s:.1f} s'}" for lv, s in tt.items())
            print(f"{name}: physics {f['physics']:.3f}, model {f['model']:.3f} after {f['train_s']:.0f} s; physics {reach}")
        print(f"results in {out} (peer.json, curve.csv, peer.png)")
    return 0


def _check_scheduler(address: str, executor: str) -> None:
    """A Dask scheduler's address, checked before the study starts (its reachability is checked on connecting)."""
    import re

    if executor != "dask":
        raise ConfigError(f"--scheduler: needs --executor dask (it is {executor})")
    host = r"(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+)"  # a name, an IPv4 address or a bracketed IPv6 one
    if not re.fullmatch(rf"(tcp|tls|inproc|ws|wss)://{host}(:\d{{1,5}})?/?|{host}:\d{{1,5}}", address):
        raise ConfigError(f"--scheduler {short(address, 60)}: not a scheduler address; allowed: tcp://HOST:PORT")


def _pair(text: str, flag: str) -> tuple[float, float]:
    import math

    try:
        m, sd = (float(x) for x in text.split(","))
    except ValueError:
        raise ConfigError(f"{flag}: {text[:40]!r}; allowed: MEAN,SD (the target's speed, e.g. 450,10)") from None
    if not (math.isfinite(m) and math.isfinite(sd) and 0 < m <= 1000 and 0 <= sd <= 500):
        raise ConfigError(f"{flag}: {text[:40]!r}; allowed: MEAN in (0, 1000], SD in [0, 500]")
    return m, sd


def _study(path: str, condition: str) -> dict:
    from ..config.schema import read_json
    from ..studies.segments import checked_study

    f = Path(path)
    f = f / "results.json" if f.is_dir() else f
    return checked_study(read_json(f), str(f), condition)


def cmd_compare(a: argparse.Namespace) -> int:
    from ..runtime.files import claim, dumps, write_json_atomic, write_text_atomic
    from ..studies.segments import compare, table

    labels = tuple(x.strip() for x in a.labels.split(","))
    if len(labels) != 2 or not all(labels) or labels[0] == labels[1]:
        raise ConfigError(f"--labels {a.labels[:60]!r}: give two different names, comma-separated")
    ra, rb = _study(a.a, a.condition), _study(a.b, a.condition)
    if ra["schedule"] != rb["schedule"] or ra["block"] != rb["block"] or len(ra["blocks"]) != len(rb["blocks"]):
        raise ConfigError(f"{a.b}: schedule: differs from {a.a}'s; compare studies of the same schedule and blocks")
    if len(ra["blocks"][0][a.condition]["runs"]) != len(rb["blocks"][0][a.condition]["runs"]):
        raise ConfigError(f"{a.b}: seeds: differ from {a.a}'s")
    rows = compare(ra, rb, a.condition, labels, a.tolerance)
    text = table(rows, labels)
    if a.out:
        who = owner("compare", a=place_key(a.a, a.out), b=place_key(a.b, a.out), condition=a.condition,
                    labels=list(labels), tolerance=a.tolerance)  # fmt: skip
        with claim(Path(a.out), a.force, who) as out:
            write_text_atomic(out / "compare.md", f"{a.condition}: {labels[0]} = {a.a}, {labels[1]} = {a.b}\n\n{text}")
            write_json_atomic(out / "compare.json", {"condition": a.condition, "labels": list(labels), "a": a.a,
                                                     "b": a.b, "tolerance": a.tolerance, "segments": rows})  # fmt: skip
    print(dumps(rows) if a.json else text, end="" if not a.json else "\n")
    return 0


def cmd_screenshot(a: argparse.Namespace) -> int:
    from ..runtime.screenshot import screenshot  # lazy: see the module's docstring

    out = screenshot(Path(a.recording), Path(a.png), a.width, a.height, a.settle)
    print(f"screenshot of {a.recording}: {out}")
    return 0


def _settle(s: str) -> float:
    v = _number(s)
    if not 0.0 <= v <= 600.0:  # nan fails this too
        raise argparse.ArgumentTypeError(f"{v} seconds is out of range; allowed: 0 to 600")
    return v


def _whole(s: str, lo: int, hi: int) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s[:20]!r} is not a whole number") from None
    if not lo <= v <= hi:
        raise argparse.ArgumentTypeError(f"{v} is out of range; allowed: {lo} to {hi:,}")
    return v


def _number(s: str) -> float:
    """A flag's value as a float, refused in the words every number flag uses."""
    try:
        return float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s[:20]!r} is not a number") from None


def _tolerance(s: str) -> float:
    v = _number(s)
    if not 0 <= v <= 1:  # NaN fails this too
        raise argparse.ArgumentTypeError(f"{s[:20]!r} is out of range; allowed: 0 to 1 (a block score)")
    return v


def _nonneg_float(s: str) -> float:
    v = _number(s)
    if not 0 <= v < float("inf"):  # NaN fails this too
        raise argparse.ArgumentTypeError(f"{s[:20]!r} is out of range; allowed: a finite number >= 0")
    return v


def _positive(s: str) -> int:
    return _whole(s, 1, 10_000_000)


def _nonneg(s: str) -> int:
    return _whole(s, 0, 2**63 - 1)


def _threads(s: str) -> int:
    return _whole(s, 1, os.cpu_count() or 1)


def main(argv: list[str] | None = None) -> int:
    # Rerun's writer logs its own failures to stderr in several lines; ours say it in one (RUST_LOG set by the
    # user wins)
    os.environ.setdefault("RUST_LOG", "off")
    a = parser().parse_args(argv)
    try:
        return a.fn(a)
    except InputError as e:
        print(f"anytime: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("anytime: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (| head): nothing left to say
        sys.stderr.close()
        return 141
    except OSError as e:  # a path the OS refuses (too long, a folder, no permission): results are written atomically
        name = f"{short(str(e.filename), 80)}: " if e.filename is not None else ""
        print(InputError(f"anytime: error: {name}{e.strerror or e}"), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
