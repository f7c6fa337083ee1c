"""The fuzz driver of ``test_hostile.py``: run in a child process, so that a native crash fails the
test instead of killing the suite. Mutates the shipped scenarios, a strategy file, a state file, a
model file and a study's ``results.json`` (for ``compare``) at random (types, magnitudes,
infinities, NaN, deletions, duplications, members), draws the cross-key settings (episode length
against delays, elitism against population, ``--quick`` against the schedule), and hands every
reader special files (FIFOs, devices, folders, sparse giants). Each outcome must be a one-line
error of the project's own kind, or a run with finite results; a hang fails the test's timeout.

Usage: python tests/hostile_fuzz.py EXAMPLES SEED
"""

import copy
import dataclasses
import io
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as fixed_seed
from hypothesis import strategies as st

from anytime_learning.agents.defaults import default_strategies
from anytime_learning.agents.rules import StrategyError, dump, from_dict
from anytime_learning.experiments.config.scenario import SCENARIOS, load
from anytime_learning.experiments.config.schema import ConfigError, parse_yaml, read_json, read_yaml, to_dict
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.experiments.runtime.evaluate import evaluate
from anytime_learning.experiments.runtime.files import dumps
from anytime_learning.experiments.studies.diagnose import load_model
from anytime_learning.experiments.studies.segments import checked_study, compare, table
from anytime_learning.learning import state
from anytime_learning.learning.state import StateError
from anytime_learning.world.errors import InputError

VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.sampled_from([0, -1, 1, 2**63, 10**9, 10**400]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([math.inf, -math.inf, math.nan, 1e308, -1e308, 1e-300]),
    st.text(max_size=30), st.lists(st.integers(-5, 5), max_size=4), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)  # fmt: skip
KINDS = st.sampled_from(["set", "delete", "duplicate", "nest", "scale"])


def paths(tree: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += paths(v, (*prefix, i))
    return out


def mutate(tree: object, path: tuple, kind: str, value: object) -> tuple[object, str | None]:
    """The mutated tree, and YAML text when the mutation cannot be a tree (a duplicated key)."""
    tree = copy.deepcopy(tree)
    if not path:
        return (value if kind == "set" else tree), None
    parent = tree
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    if kind == "delete":
        del parent[last]
    elif kind == "nest":
        parent[last] = {"x": [{"y": parent[last]}]}
    elif kind == "scale" and isinstance(parent[last], (int, float)) and not isinstance(parent[last], bool):
        parent[last] = parent[last] * 1e12 if isinstance(value, bool) and value else -parent[last] * 3
    elif kind == "duplicate" and isinstance(parent, dict):
        text = yaml.safe_dump(tree, sort_keys=False)
        key = f"{last}: {json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else '.nan'}"
        return tree, text + ("\n" if not text.endswith("\n") else "") + (key if len(path) == 1 else "")
    else:
        parent[last] = value
    return tree, None


OUTCOMES = {"error": 0, "ran": 0}


def bomb(raw: bytes, key: str, n: int) -> bytes:
    """``raw`` (an .npz) with member ``key``'s header declaring ``n`` float64s and no data."""
    import zipfile

    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    h = io.BytesIO()
    np.lib.format.write_array_header_1_0(h, {"descr": "<f8", "fortran_order": False, "shape": (n,)})
    members[f"{key}.npy"] = h.getvalue()
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for k, v in members.items():
            z.writestr(k, v)
    return out.getvalue()


def one_line(e: Exception) -> None:
    msg = str(e)
    assert msg and "\n" not in msg and len(msg) < 600, msg
    OUTCOMES["error"] += 1


def check_scenario(text: str, tmp: Path) -> None:
    f = tmp / "s.yaml"
    f.write_text(text)
    try:
        sc = load(f)
    except ConfigError as e:
        one_line(e)
        return
    sc = dataclasses.replace(sc, evaluation=dataclasses.replace(sc.evaluation, batch=8))
    for world in ("physics", "model"):
        pay = evaluate(default_strategies()[:1], sc, world, 8, 0).payoffs
        assert np.isfinite(pay).all() and ((pay >= 0) & (pay <= 1)).all(), (world, pay)
    OUTCOMES["ran"] += 1


def check_strategy(text: str) -> None:
    try:
        st_ = from_dict(parse_yaml(text, "s.yaml"), "s.yaml")
    except (ConfigError, StrategyError) as e:
        one_line(e)
        return
    pay = evaluate([st_], load("normal"), "model", 8, 0).payoffs
    assert np.isfinite(pay).all()
    OUTCOMES["ran"] += 1


def study_tree() -> dict:
    """A small study's results.json: 2 segments, 8 blocks, 2 runs of 2 conditions."""
    sched = [{"first": 1, "last": 40, "mean": 250.0, "sd": 33.3}, {"first": 41, "last": 80, "mean": 450.0, "sd": 10.0}]
    rng = np.random.default_rng(0)
    blocks = []
    for b in range(8):
        runs = {c: rng.uniform(0.3, 0.9, 2).round(3).tolist() for c in ("anytime", "baseline")}
        blocks.append({"first_episode": 10 * b + 1, **{c: {"mean": float(np.mean(r)), "runs": r} for c, r in runs.items()},
                       "p_values": {"anytime vs baseline": 0.5}})  # fmt: skip
    return {"schedule": sched, "block": 10, "blocks": blocks, "conditions": ["anytime", "baseline"]}


def check_compare(text: str, tmp: Path) -> None:
    f = tmp / "results.json"
    f.write_text(text)
    try:
        r = checked_study(read_json(f), str(f), "anytime")
    except ConfigError as e:
        one_line(e)
        return
    rows = compare(r, r, "anytime", ("a", "b"), 0.05)
    table(rows, ("a", "b"))
    json.loads(dumps(rows))  # strict JSON
    for row in rows:
        for part in ("segment", "second_half"):
            assert all(0 <= row[part][k] <= 1 for k in ("a", "b")), row
    OUTCOMES["ran"] += 1


def check_model(text: str, tmp: Path, sc) -> None:
    f = tmp / "m.yaml"
    f.write_text(text)
    try:
        model = load_model(str(f))
    except ConfigError as e:
        one_line(e)
        return
    sc = dataclasses.replace(sc, world=dataclasses.replace(sc.world, model=model))
    pay = evaluate(default_strategies()[:1], sc, "model", 8, 0).payoffs
    assert np.isfinite(pay).all() and ((pay >= 0) & (pay <= 1)).all(), pay
    OUTCOMES["ran"] += 1


def check_cross(data: st.DataObject, sc) -> None:
    """The settings whose allowed ranges are fine alone and clashed together."""
    steps = data.draw(st.integers(1, 12))
    delay = data.draw(st.integers(0, 10))
    pop = data.draw(st.integers(2, 8))
    elitism = data.draw(st.integers(0, 10))
    text = yaml.safe_dump({"extends": "normal", "name": "cross", "world": {"task": {"steps": steps}, "model": {
        "extensions": {"actuation_delay": {"steps": delay}}}}, "learning": {"population": pop, "elitism": elitism,
                                                                            "episodes": 4}})  # fmt: skip
    f = TMP / "cross.yaml"
    f.write_text(text)
    try:
        c = load(f)
    except ConfigError as e:
        one_line(e)
        assert elitism >= pop, e  # the only clash refused at load
        return
    learner = new_learner(c, 0)
    learner.step()
    assert np.isfinite(learner.state.fitness).all()
    pay = evaluate(default_strategies()[:1], c, "model", 8, 0).payoffs
    assert np.isfinite(pay).all()
    OUTCOMES["ran"] += 1


def check_special(data: st.DataObject, tmp: Path, sc) -> None:
    """Every reader handed a file that is not a regular file of ours: refused at once, in one line."""
    kind = data.draw(st.sampled_from(["fifo", "folder", "dev_zero", "dev_null", "dev_urandom", "sparse", "link_fifo"]))
    reader = data.draw(st.sampled_from(["yaml", "json", "state", "scenario", "model"]))
    f = tmp / f"special-{kind}"
    if f.exists() or f.is_symlink():
        f.unlink() if not f.is_dir() else f.rmdir()
    if kind == "fifo":
        os.mkfifo(f)
    elif kind == "folder":
        f.mkdir()
    elif kind.startswith("dev_"):
        f.symlink_to("/dev/" + kind[4:])
    elif kind == "sparse":
        with open(f, "wb") as h:
            h.truncate(data.draw(st.sampled_from([(1 << 20) + 1, 300 << 20, 2 << 30])))
    else:
        target = tmp / "special-target-fifo"
        if not target.exists():
            os.mkfifo(target)
        f.symlink_to(target)
    try:
        if reader == "yaml":
            read_yaml(f)
        elif reader == "json":
            read_json(f)
        elif reader == "state":
            state.load(f, sc.learning, sc.world.task, sc.world.model, "tag")
        elif reader == "scenario":
            load(f)
        else:
            load_model(str(f))
    except InputError as e:
        one_line(e)
        return
    raise AssertionError(f"{kind} read by {reader} without an error")


TMP = Path(tempfile.mkdtemp())


def main(examples: int, seed: int) -> None:
    tmp = TMP
    trees = {p.name: yaml.safe_load(p.read_text()) for p in sorted(SCENARIOS.glob("*.yaml"))}
    # mutated files that extend a shipped one must find it: write the bases beside them
    for name in trees:
        (tmp / name).write_text((SCENARIOS / name).read_text())
    strat = yaml.safe_load(dump(default_strategies()[2]))
    sc = load("normal")
    learner = new_learner(sc, 0)
    for _ in range(2):
        learner.step()
    good = state.dumps(learner, "tag")
    arrays = dict(np.load(io.BytesIO(good)))
    counts = {"scenario": 0, "strategy": 0, "state": 0, "compare": 0, "model": 0, "cross": 0, "special": 0}
    results = study_tree()
    model_tree = to_dict(load_model(None))
    model_tree["extensions"] = {"speed_lag": {"tracker": 1.0, "target": 0.5}, "turn_rate_limit": {"tracker_deg": 30.0},
                                "actuation_delay": {"steps": 1}}  # fmt: skip

    @fixed_seed(seed)  # the same examples on every machine: CI runs what a local run ran
    @settings(max_examples=examples, deadline=None, derandomize=False, database=None, suppress_health_check=list(HealthCheck))
    @given(st.data())
    def fuzz(data: st.DataObject) -> None:
        what = data.draw(
            st.sampled_from(["special", "scenario", "scenario", "strategy", "state", "compare", "model", "cross", "special"])
        )
        counts[what] += 1
        if what == "cross":
            return check_cross(data, sc)
        if what == "special":
            return check_special(data, tmp, sc)
        if what in ("compare", "model"):
            tree = results if what == "compare" else model_tree
            new, text = mutate(tree, data.draw(st.sampled_from(paths(tree))), data.draw(KINDS), data.draw(VALUES))
            if what == "compare":
                if text is not None:  # a duplicated key: JSON keeps the last
                    return
                try:
                    text = json.dumps(new)  # NaN and Infinity as a tamperer writes them
                except (TypeError, ValueError):
                    return
                return check_compare(text, tmp)
            if text is None:
                try:
                    text = yaml.safe_dump(new, sort_keys=False, allow_unicode=True)
                except (yaml.YAMLError, ValueError):
                    return
            return check_model(text, tmp, sc)
        if what == "state":
            z = dict(arrays)
            key = data.draw(st.sampled_from(sorted(z)))
            op = data.draw(st.sampled_from(["shift", "nan", "drop", "dtype", "meta", "truncate", "member", "bomb"]))
            if op == "shift" and z[key].dtype.kind in "iuf":
                z[key] = z[key] + data.draw(st.sampled_from([100, -100, 10**6, 1]))
            elif op == "nan" and z[key].dtype.kind == "f" and z[key].size:
                z[key] = z[key].copy()
                z[key].flat[0] = data.draw(st.sampled_from([np.nan, np.inf, -1e300]))
            elif op == "drop":
                del z[key]
            elif op == "dtype":
                try:
                    z[key] = z[key].astype(data.draw(st.sampled_from(["<U3", "int8", "float32", "bool"])))
                except (ValueError, OverflowError):  # names that are not numbers: no such file to test
                    return
            elif op == "meta":
                meta = json.loads(str(z["meta"]))
                field = data.draw(st.sampled_from(sorted(meta)))
                meta[field] = data.draw(VALUES)
                z["meta"] = np.array(json.dumps(meta, default=str))
            elif op == "member":
                z[data.draw(st.sampled_from(["extra", "pop_extra", "x" * 60]))] = np.zeros(data.draw(st.integers(0, 10_000)))
            buf = io.BytesIO()
            np.savez(buf, **z)
            raw = buf.getvalue()
            if op == "bomb":  # a member whose header claims a shape far larger than the file
                raw = bomb(raw, key, data.draw(st.sampled_from([10**6, 10**9, 10**12])))
            if op == "truncate":
                raw = raw[: data.draw(st.integers(0, len(raw)))]
            f = tmp / "state.npz"
            f.write_bytes(raw)
            try:
                learned = state.load(f, sc.learning, sc.world.task, sc.world.model, "tag")
            except StateError as e:
                one_line(e)
                return
            learned.step()
            assert np.isfinite(learned.state.fitness).all()
            OUTCOMES["ran"] += 1
            return
        tree = trees[data.draw(st.sampled_from(sorted(trees)))] if what == "scenario" else strat
        path = data.draw(st.sampled_from(paths(tree)))
        new, text = mutate(tree, path, data.draw(KINDS), data.draw(VALUES))
        if text is None:
            try:
                text = yaml.safe_dump(new, sort_keys=False, allow_unicode=True)
            except (yaml.YAMLError, ValueError):
                return
        if what == "scenario":
            check_scenario(text, tmp)
        else:
            check_strategy(text)

    fuzz()
    print(json.dumps({"examples": sum(counts.values()), **counts, **OUTCOMES}))


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 0)
