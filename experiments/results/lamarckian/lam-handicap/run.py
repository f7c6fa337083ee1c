"""Do new Lamarckian rules hurt because they inherit their parent's strength and win conflicts untested?"""

import json
import sys

import numpy as np

from anytime_learning.experiments.config.scenario import load
from anytime_learning.experiments.studies import learning as ls
from anytime_learning.experiments.studies.learn import with_model
from anytime_learning.learning import operators as op

variant = sys.argv[1]
orig = op._one


def handicapped(st, j, lo, hi, turn=None, speed=None, fresh=False):
    r = orig(st, j, lo, hi, turn, speed, fresh)
    r.var = np.ones(1)  # strength = mean - sd_weight * 1: below its parent until profit sharing re-estimates it
    return r


if variant == "handicap":
    op._one = handicapped
sc, info, _ = with_model(load("scenario.yaml"), "calibrate", 100, 0)
res = ls.curve_study(sc, 5, [100, 500], 1)
ph = res["physics_score_at"]
print(variant, {g: (round(v["mean"], 3), round(min(v["runs"]), 3)) for g, v in ph.items()}, flush=True)
json.dump(res, open(f"lam_{variant}.json", "w"), default=str)
