"""Per-effect figures of the observable matrices in this folder (and of any degradation-*.jsonl beside them)."""

import collections
import json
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


def main(folder: Path) -> None:
    b, c, w = (rows(folder / f"{k}.jsonl") for k in ("blind", "controls", "withheld"))
    print("\n".join(blind_lines(b)))
    print(f"\ncontrols: nothing named in {sum(not r['named'] for r in c)}/{len(c)}")
    print(f"withheld: unexplained in {sum(not r['explained'] for r in w)}/{len(w)}")
    for p in sorted(folder.glob("degradation-*.jsonl")):
        d = rows(p)
        fx = [r for r in d if r["spec"]]
        ctl = [r for r in d if not r["spec"]]
        cov = [x for r in fx for x in r["covered"].values()]
        print(
            f"\n{p.stem}: named alone {sum(set(r['named']) == set(r['spec']) for r in fx)}/{len(fx)}, "
            f"coverage {sum(cov)}/{len(cov)}, controls clean {sum(not r['named'] for r in ctl)}/{len(ctl)}"
        )
        print("\n".join(blind_lines(fx)))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent)
