"""The fuzz driver of ``test_hostile.py``: run in a child process, so that a native crash fails the
test instead of killing the suite. Mutates the shipped scenarios, a strategy file and a state file
at random (types, magnitudes, infinities, NaN, deletions, duplications) and checks each outcome:
a one-line error of the project's own kind, or a run with finite results.

Usage: python tests/hostile_fuzz.py EXAMPLES SEED
"""

import copy
import dataclasses
import io
import json
import math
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
from anytime_learning.experiments.config.schema import ConfigError, parse_yaml
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.experiments.runtime.evaluate import evaluate
from anytime_learning.learning import state
from anytime_learning.learning.state import StateError

VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.sampled_from([0, -1, 1, 2**63, 10**9]),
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


def main(examples: int, seed: int) -> None:
    tmp = Path(tempfile.mkdtemp())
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
    counts = {"scenario": 0, "strategy": 0, "state": 0}

    @fixed_seed(seed)  # the same examples on every machine: CI runs what a local run ran
    @settings(max_examples=examples, deadline=None, derandomize=False, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(st.data())
    def fuzz(data: st.DataObject) -> None:
        what = data.draw(st.sampled_from(["scenario", "scenario", "strategy", "state"]))
        counts[what] += 1
        if what == "state":
            z = dict(arrays)
            key = data.draw(st.sampled_from(sorted(z)))
            op = data.draw(st.sampled_from(["shift", "nan", "drop", "dtype", "meta", "truncate"]))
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
            buf = io.BytesIO()
            np.savez(buf, **z)
            raw = buf.getvalue()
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
            assert np.isfinite(learned.fitness).all()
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
