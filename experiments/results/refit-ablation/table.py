"""The refit ablation's table (ablation.md) from the curve files here and the robust ablation's rows.

Each *.json here is `anytime study-learning curve --scenario S --seeds 5 --generations 100,400,1600 --out DIR`'s
curve.json. The rows without refits for the boat, the heavy and the third hull are robust-ablation's `models: 1`
rows (the same learn() on the same first calibration, which the 100-generation figures confirm to the bit).
"""

import json
from pathlib import Path

HERE = Path(__file__).parent
GENS = ("100", "400", "1600")


def cells(model: list[list[float]], physics: list[list[float]]) -> list[str]:
    out = []
    for m, p in zip(model, physics, strict=True):
        gaps = [a - b for a, b in zip(m, p, strict=True)]
        out.append(f"{sum(p) / len(p):.3f} ({sum(m) / len(m):.3f}; {min(gaps):+.3f} to {max(gaps):+.3f})")
    return out


def from_curve(name: str) -> list[str]:
    d = json.loads((HERE / f"{name}.json").read_text())
    return cells([d["model_score"][g]["runs"] for g in GENS], [d["physics_score_at"][g]["runs"] for g in GENS])


def from_robust(world: str) -> list[str]:
    rows = json.loads((HERE.parent / "robust-ablation" / "ablation.json").read_text())[world]["rows"]
    rows = [r for r in rows if r["models"] == 1]
    by = {g: [r for r in rows if str(r["generations"]) == g] for g in GENS}
    return cells([[r["model"] for r in by[g]] for g in GENS], [[r["physics"] for r in by[g]] for g in GENS])


ROWS = [
    ("boat (`normal.yaml`)", "off", from_robust("boat")),
    ("boat (`normal.yaml`)", "on", from_curve("boat")),
    ("heavy hull (`heavy.yaml`)", "off", from_robust("heavy")),
    ("heavy hull (`heavy.yaml`)", "on", from_curve("heavy")),
    ("third hull (`third.yaml`)", "off", from_robust("third")),
    ("third hull (`third.yaml`)", "on", from_curve("third")),
    ("fourth hull (`fourth.yaml`)", "off", from_curve("fourth-off")),
    ("fourth hull (`fourth.yaml`)", "on", from_curve("fourth")),
    ("boat, current (21, -27) named (`current2-named.yaml`)", "on", from_curve("current2-named")),
    ("boat, current (21, -27) withheld (`current2-withheld.yaml`)", "on", from_curve("current2-withheld")),
]

if __name__ == "__main__":
    lines = ["| world | refits | 100 | 400 | 1600 |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {w} | {r} | " + " | ".join(c) + " |" for w, r, c in ROWS]
    (HERE / "ablation.md").write_text(
        "Physics score at 100 / 400 / 1600 generations, 5 seeds (in brackets: the model score, and the model-to-physics"
        " gap per seed, min to max).\n\n" + "\n".join(lines) + "\n"
    )
    print("\n".join(lines))
