"""Per-effect figures of the observable matrices in this folder, and the degradation table over the pose tracker's
position noise (the matrices of ``degradation-sd*/``, with this folder's as the 5-unit row)."""

import collections
import json
import statistics
import sys
from pathlib import Path


def rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def blind_lines(b: list[dict]) -> list[str]:
    named, cov = collections.defaultdict(list), collections.defaultdict(list)
    for r in b:
        if r["spec"]:
            (e,) = r["spec"]
            named[e].append(set(r["named"]) == {e})
            cov[e] += list(r["covered"].values())
    out = [f"| {e} | {sum(v)}/{len(v)} | {sum(cov[e])}/{len(cov[e])} |" for e, v in named.items()]
    return ["| effect | named alone | interval holds the truth |", "| --- | --- | --- |", *out]


def matrices(folder: Path) -> tuple[list[dict], list[dict], list[dict]]:
    return tuple(rows(folder / f"{k}.jsonl") for k in ("blind", "controls", "withheld"))


def degradation_line(sd: float, folder: Path) -> str:
    b, c, w = matrices(folder)
    cov = [x for r in b for x in r["covered"].values()]
    per = collections.defaultdict(list)
    for r in b:
        per[next(iter(r["spec"]))].append(set(r["named"]) == set(r["spec"]))
    worst = min(sum(v) / len(v) for v in per.values())
    wall = statistics.median(r["wall_s"] for r in b + c + w)
    return (
        f"| {sd:g} | {sum(set(r['named']) == set(r['spec']) for r in b)}/{len(b)} ({worst:.0%}) | {sum(cov)}/{len(cov)} "
        f"| {sum(not r['named'] for r in c)}/{len(c)} | {sum(not r['explained'] for r in w)}/{len(w)} | {wall:.1f} |"
    )


def main(folder: Path) -> None:
    b, c, w = matrices(folder)
    print("\n".join(blind_lines(b)))
    print(f"\ncontrols: nothing named in {sum(not r['named'] for r in c)}/{len(c)}")
    print(f"withheld: unexplained in {sum(not r['explained'] for r in w)}/{len(w)}")
    levels = {float(p.name.removeprefix("degradation-sd")): p for p in folder.glob("degradation-sd*") if p.is_dir()}
    if levels:
        levels[json.loads((folder / "summary.json").read_text()).get("position_sd", 5.0)] = folder
        print(
            "\n| position noise (units) | named alone (worst effect) | interval holds the truth | controls with nothing "
            "named | withheld: unexplained | median wall (s) |"
        )
        print("| --- | --- | --- | --- | --- | --- |")
        for sd in sorted(levels):
            print(degradation_line(sd, levels[sd]))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent)
