"""Can SAMUEL's rule language hold what PPO learns in the physics world? (A diagnosis of the ceiling; needs the rl
extra and scikit-learn, which the project does not depend on.)

PPO practises in the physics world for BUDGET_S seconds (``anytime peer --model physics``'s PPO side). Its greedy
actions on the states it visits in physics (4000 episodes) are fitted by a decision tree of at most K leaves. Each
leaf is an interval box over the six coarse sensors, that is one rule, and the boxes do not overlap, so exactly one
rule fires and conflict resolution plays no part. Each tree is written as a strategy file and scored in physics and
on the model ``anytime learn`` calibrates for the same seed. Last, SAMUEL learns on that model for 400 generations
from a population holding 5 copies of the largest tree: does its search keep, improve or lose it?

    python3 experiments/results/peer-ceiling/distill.py SCENARIO BUDGET_S SEED K1,K2,... OUT_DIR
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from anytime_learning.agents.rules import SIZES, Strategy, dump
from anytime_learning.agents.sensors import N_SENSORS, SPEEDS, STRAIGHT
from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.peer import ppo
from anytime_learning.experiments.peer.env import command, observe
from anytime_learning.experiments.peer.race import answer
from anytime_learning.experiments.runtime import evaluate as ev
from anytime_learning.experiments.runtime.build import new_learner
from anytime_learning.experiments.studies.learn import advance, with_model
from anytime_learning.world.physics import PhysicsWorld
from anytime_learning.world.rollout import Episodes


def visited(scenario, net, episodes: int, seed: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The coarse sensors and PPO's greedy action at every step of ``episodes`` physics episodes."""
    w = scenario.world
    ep = Episodes(PhysicsWorld(w.physics), w.task, w.target, ev.episode_noise(scenario, episodes, seed))
    last = np.full(ep.n, STRAIGHT, np.int64)
    xs, ys = [], []
    while not ep.done:
        obs = observe(ep.readings(), last, w.task.steps)
        a, _ = net.predict(obs, deterministic=True)
        xs.append(obs)
        ys.append(a)
        last, turn, speed = command(a)
        ep.step(turn, speed)
    return np.concatenate(xs), np.concatenate(ys), float(ep.outcome().payoff.mean())


def as_strategy(tree: DecisionTreeClassifier, name: str) -> Strategy:
    """One rule per leaf: the leaf's box, and its most frequent action."""
    t = tree.tree_
    lo, hi, act = [], [], []

    def walk(node: int, low: np.ndarray, high: np.ndarray) -> None:
        if t.children_left[node] < 0:
            lo.append(low)
            hi.append(high)
            act.append(int(tree.classes_[np.argmax(t.value[node][0])]))
            return
        f, cut = t.feature[node], int(np.floor(t.threshold[node]))
        left, right = high.copy(), low.copy()
        left[f], right[f] = min(high[f], cut), max(low[f], cut + 1)
        walk(t.children_left[node], low, left)
        walk(t.children_right[node], right, high)

    walk(0, np.zeros(N_SENSORS, np.int64), SIZES.astype(np.int64) - 1)
    a = np.array(act)
    return Strategy(np.array(lo), np.array(hi), a // len(SPEEDS), a % len(SPEEDS), name=name)


def main(path: str, budget_s: float, seed: int, leaves: list[int], out: Path) -> None:
    scenario = load(path)
    net = ppo.make(scenario, ppo.PeerConfig(world="physics"), seed)
    curve = ppo.phase(net, scenario, ppo.PeerConfig(world="physics", eval_every_s=budget_s), budget_s, seed)
    x, y, ppo_payoff = visited(scenario, net, 4000, seed + 1000)
    calibrated, _, _ = with_model(scenario, "calibrate", seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k in leaves:
        tree = DecisionTreeClassifier(max_leaf_nodes=k, random_state=0).fit(x, y)
        s = as_strategy(tree, f"ppo-tree-{k}")
        (out / f"tree{k}.yaml").write_text(dump(s))
        rows.append({"leaves": k, "rules": len(s), "agreement": float(tree.score(x, y)),
                     "physics": float(ev.evaluate([s], scenario, "physics", 2000, 99).mean),
                     "calibrated_model": float(ev.evaluate([s], calibrated, "model", 2000, 99).mean)})  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    learner = new_learner(calibrated, seed)
    for i in range(5):
        learner.state.population[i] = s.copy()
    seeded = {}
    for g in range(1, 401):
        advance(learner)
        if g in (1, 100, 400):
            best = answer(learner)
            seeded[g] = {w: float(ev.evaluate([best], calibrated, w, 2000, 99).mean) for w in ("model", "physics")}
            print(g, json.dumps(seeded[g]), flush=True)
    result = {"scenario": path, "budget_s": budget_s, "seed": seed, "ppo_final": curve[-1],
              "ppo_on_the_fitted_states": ppo_payoff, "states": len(x), "trees": rows,
              "samuel_from_the_largest_tree": seeded}  # fmt: skip
    (out / "distill.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), [int(k) for k in sys.argv[4].split(",")], Path(sys.argv[5]))
