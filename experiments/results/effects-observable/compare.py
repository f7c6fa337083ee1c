"""The model monitor from a deployment's record against the privileged run's conditions (``../effects-boat``):
second half of each effect segment, per block a Welch test over the 5 seeds."""

import csv
from pathlib import Path

import numpy as np
from scipy import stats

HERE = Path(__file__).parent
SEGMENTS = {"range bias": (176, 250), "late commands": (376, 450)}


def blocks(path: Path, first: int, last: int) -> list[dict]:
    rows = csv.DictReader(path.open())
    return [r for r in rows if int(r["first_episode"]) >= first and int(r["last_episode"]) <= last]


def seeds(row: dict, condition: str) -> list[float]:
    return [float(row[f"{condition}_seed{s}"]) for s in range(5)]


for name, (a, b) in SEGMENTS.items():
    new, old = blocks(HERE / "blocks.csv", a, b), blocks(HERE.parent / "effects-boat" / "blocks.csv", a, b)
    mean = lambda rows, c: np.mean([np.mean(seeds(r, c)) for r in rows])
    print(
        f"{name}: observable anytime_model {mean(new, 'anytime_model'):.3f}; privileged anytime_model "
        f"{mean(old, 'anytime_model'):.3f}, anytime {mean(old, 'anytime'):.3f}, baseline {mean(old, 'baseline'):.3f}"
    )
    for other in ("anytime", "baseline"):
        ahead = sig = 0
        for rn, ro in zip(new, old, strict=True):
            x, y = seeds(rn, "anytime_model"), seeds(ro, other)
            ahead += np.mean(x) > np.mean(y)
            sig += np.mean(x) > np.mean(y) and stats.ttest_ind(x, y, equal_var=False).pvalue < 0.05
        print(f"  vs {other}: ahead in {ahead} of {len(new)} blocks, significantly in {sig}")
