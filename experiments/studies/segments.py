"""The paper's result per segment, and two studies compared segment by segment.

The paper's claim is about each environment after a change: once learning has caught up (the
second half of the segment), the anytime learner does better than the baseline. ``segments``
counts, for every pair of conditions, the second-half blocks where the first is ahead and those
where Welch's test says so at 0.05. ``compare`` sets one condition of two studies side by side
(say the turn monitor on and off, or case-based restarts against the paper's): the mean score over
each segment and its second half, with a p-value over the runs, and the blocks each needs to come
back to within ``tolerance`` of its level before the change.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from ...agents.rules import is_finite_number, is_whole_number
from ..config.schema import ConfigError

ALPHA = 0.05
MAX_BLOCKS = 100_000


def checked_study(r: object, source: str, condition: str) -> dict:
    """``r`` (a study's ``results.json``) if :func:`compare` can read ``condition`` from it; else
    a one-line error naming the file and key. Every score must be finite and in [0, 1]."""

    def bad(key: str, msg: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: {msg}")

    if not isinstance(r, dict):
        raise bad("<top>", "not a study's results (expected a mapping)")
    for key in ("schedule", "block", "blocks", "conditions"):
        if key not in r:
            raise bad(key, "missing; run the study again with this version of anytime run")
    conds = r["conditions"]
    if not (isinstance(conds, list) and conds and all(isinstance(c, str) for c in conds)):
        raise bad("conditions", "expected a list of condition names")
    if condition not in conds:
        raise bad("conditions", f"{condition} is not among them; allowed: {', '.join(c[:30] for c in conds[:10])}")
    block = r["block"]
    if not (is_whole_number(block) and 1 <= block <= 10_000_000):
        raise bad("block", "expected a whole number of episodes >= 1")
    blocks = r["blocks"]
    if not (isinstance(blocks, list) and 1 <= len(blocks) <= MAX_BLOCKS):
        raise bad("blocks", f"expected a list of 1 to {MAX_BLOCKS:,} blocks")
    n_runs = None
    for i, b in enumerate(blocks):
        c = b.get(condition) if isinstance(b, dict) else None
        runs = c.get("runs") if isinstance(c, dict) else None
        if not (isinstance(runs, list) and runs and all(_score(x) for x in runs)):
            raise bad(f"blocks[{i}].{condition}.runs", "expected a list of scores, each finite and in [0, 1]")
        if c.get("mean") is not None and not _score(c["mean"]):
            raise bad(f"blocks[{i}].{condition}.mean", "expected a score, finite and in [0, 1]")
        if b.get("first_episode", i * block + 1) != i * block + 1:
            raise bad(f"blocks[{i}].first_episode", f"expected {i * block + 1} (block {i}, of {block} episodes each)")
        if n_runs is not None and len(runs) != n_runs:
            raise bad(f"blocks[{i}].{condition}.runs", f"{len(runs)} runs; block 0 has {n_runs}")
        n_runs = len(runs)
    schedule = r["schedule"]
    if not (isinstance(schedule, list) and schedule):
        raise bad("schedule", "expected a list of segments")
    last = 0
    for i, seg in enumerate(schedule):
        first_last = (seg.get("first"), seg.get("last")) if isinstance(seg, dict) else (None, None)
        if not all(is_whole_number(x) for x in first_last) or first_last[0] != last + 1 or first_last[1] < first_last[0]:
            raise bad(f"schedule[{i}]", f"expected first = {last + 1} and last >= first (whole episodes)")
        for k in ("mean", "sd", "max_turn_deg"):
            if seg.get(k) is not None and not _finite(seg[k]):
                raise bad(f"schedule[{i}].{k}", "expected a finite number or null")
        last = first_last[1]
    if -(-last // block) != len(blocks):
        raise bad("blocks", f"{len(blocks)} blocks; the schedule's {last} episodes in blocks of {block} make {-(-last // block)}")
    return r


def _finite(x: object) -> bool:
    return is_finite_number(x) and abs(x) <= 1e300  # an integer of 400 digits is no score


def _score(x: object) -> bool:
    return _finite(x) and 0.0 <= x <= 1.0


def _env(seg: dict) -> dict:
    return {k: seg[k] for k in ("mean", "sd", "max_turn_deg") if seg.get(k) is not None}


def segments(schedule: list[dict], block: int, blocks: list[dict], conditions: list[str]) -> list[dict]:
    """Per segment of ``schedule`` (``anytime.schedule`` as data), its second half's blocks by pair."""
    out = []
    for seg in schedule:
        own = [b for b in blocks if seg["first"] <= b["first_episode"] <= seg["last"]]
        half = own[len(own) // 2 :]
        entry: dict = {"first": seg["first"], "last": seg["last"], "env": _env(seg), "second_half_blocks": len(half)}
        for c in conditions:
            entry[c] = {"mean": _mean([b[c]["mean"] for b in own]), "second_half_mean": _mean([b[c]["mean"] for b in half])}
        pairs = {}
        for pair in half[0]["p_values"] if half else {}:
            a, z = pair.split(" vs ")
            ahead = sum(b[a]["mean"] > b[z]["mean"] for b in half)
            sig = sum(b[a]["mean"] > b[z]["mean"] and (b["p_values"][pair] or 1.0) < ALPHA for b in half)
            pairs[pair] = {"ahead": ahead, "significant": sig}
        entry["second_half"] = pairs
        out.append(entry)
    return out


def _mean(x: list[float]) -> float | None:
    return float(np.mean(x)) if x else None


def _runs(summary: dict, condition: str) -> np.ndarray:
    """(runs, blocks) block scores of one condition."""
    return np.array([b[condition]["runs"] for b in summary["blocks"]], float).T


def recovery_blocks(scores: np.ndarray, before: slice, after: slice, tolerance: float) -> int | None:
    """Blocks after a change until a block is within ``tolerance`` of the level before it (the
    mean of the previous segment's last two blocks); None if the segment never gets there."""
    level = float(np.mean(scores[before][-2:]))
    seg = scores[after]
    hit = np.nonzero(seg >= level - tolerance)[0]
    return int(hit[0]) + 1 if len(hit) else None


def compare(a: dict, b: dict, condition: str, labels: tuple[str, str], tolerance: float = 0.05) -> list[dict]:
    """One condition of two studies with the same schedule and blocks (``results.json`` data plus
    ``schedule`` and ``block``), per segment: means, p-values over runs and recovery."""
    sa, sb = _runs(a, condition), _runs(b, condition)
    block = a["block"]
    out = []
    prev: slice | None = None
    for seg in a["schedule"]:
        cur = slice((seg["first"] - 1) // block, (seg["last"] - 1) // block + 1)
        n = cur.stop - cur.start
        half = slice(cur.start + n // 2, cur.stop)
        entry: dict = {"first": seg["first"], "last": seg["last"], "env": _env(seg)}
        for key, part in (("segment", cur), ("second_half", half)):
            xa, xb = sa[:, part].mean(axis=1), sb[:, part].mean(axis=1)
            entry[key] = {labels[0]: float(xa.mean()), labels[1]: float(xb.mean()), "p_value": _welch(xa, xb)}
        if prev is not None:
            rec = {lab: [recovery_blocks(r, prev, cur, tolerance) for r in s] for lab, s in zip(labels, (sa, sb), strict=True)}
            entry["recovery_blocks"] = {lab: {"runs": v, "mean": _mean([x for x in v if x is not None]),
                                              "recovered": f"{sum(x is not None for x in v)}/{len(v)}"}
                                        for lab, v in rec.items()}  # fmt: skip
        out.append(entry)
        prev = cur
    return out


def _welch(x: np.ndarray, z: np.ndarray) -> float | None:
    if len(x) > 1 and (np.var(x) > 0 or np.var(z) > 0):
        return float(stats.ttest_ind(x, z, equal_var=False).pvalue)
    return None


def table(rows: list[dict], labels: tuple[str, str]) -> str:
    """``compare``'s rows as a Markdown table."""
    a, z = labels
    head = f"| segment | env | {a} | {z} | p | 2nd half {a} | 2nd half {z} | p | recovery blocks {a} | {z} |"
    lines = [head, "|" + " --- |" * 10]
    fmt = lambda x: "-" if x is None else f"{x:.3f}"
    for r in rows:
        rec = r.get("recovery_blocks", {})
        rb = lambda lab, rec=rec: "-" if lab not in rec else f"{fmt(rec[lab]['mean'])} ({rec[lab]['recovered']})"
        env = ", ".join(f"{k} {v:g}" for k, v in r["env"].items())
        s, h = r["segment"], r["second_half"]
        lines.append(f"| {r['first']}-{r['last']} | {env} | {fmt(s[a])} | {fmt(s[z])} | {fmt(s['p_value'])} | "
                     f"{fmt(h[a])} | {fmt(h[z])} | {fmt(h['p_value'])} | {rb(a)} | {rb(z)} |")  # fmt: skip
    return "\n".join(lines) + "\n"
