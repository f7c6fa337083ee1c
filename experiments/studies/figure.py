"""Figure 4 of the paper: block scores of every condition of a study, with the schedule's changes marked."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..config.scenario import Scenario
from ..runtime.files import write_bytes_atomic


def figure4(summary: dict, scenario: Scenario, path: Path) -> None:
    blocks = summary["blocks"]
    x = np.array([b["block"] + 1 for b in blocks])
    fig = Figure(figsize=(13, 4.5), dpi=120)
    ax = fig.subplots()
    colors = {"anytime_model": "tab:green", "anytime": "tab:blue", "baseline": "tab:red"}
    for c in summary.get("conditions", ["anytime", "baseline"]):
        color = colors[c]
        runs = np.array([b[c]["runs"] for b in blocks])
        m = runs.mean(axis=1)
        sd = runs.std(axis=1, ddof=1) if runs.shape[1] > 1 else np.zeros_like(m)
        ax.plot(x, m, color=color, label=f"{c} (mean of {runs.shape[1]} runs)")
        ax.fill_between(x, m - sd, m + sd, color=color, alpha=0.15, lw=0)
    pairs = list(blocks[0].get("p_values", {})) if blocks else []
    for i, pair in enumerate(pairs):  # one row of markers per pair of conditions
        sig = [b["block"] + 1 for b in blocks if b["p_values"][pair] is not None and b["p_values"][pair] < 0.05]
        if sig:
            a, z = pair.split(" vs ")  # filled with the first of the pair, rimmed with the second (either way ahead)
            ax.scatter(sig, np.full(len(sig), 1.03 + 0.03 * i), marker="v", facecolors=colors[a], edgecolors=colors[z],
                       linewidths=1.2, s=22, label=f"p < 0.05, {pair} (Welch)")  # fmt: skip
    ac = scenario.anytime
    for s in ac.schedule:
        b0 = (s.first - 1) / ac.block + 0.5
        if s.first > 1:
            ax.axvline(b0, color="gray", ls="--", lw=0.8)
        fx = "+".join(s.effects.active()) if s.effects is not None and s.effects.active() else ""
        turn = f", turns {s.max_turn_deg:g}" if s.max_turn_deg is not None else ""
        ax.text(b0 + 0.3, 0.02, f"({s.mean:g}, {s.sd:g}{turn}){chr(10) + fx if fx else ''}", color="gray", fontsize=8)
    ax.set_xlim(0.5, len(blocks) + 0.5)
    ax.set_ylim(0.0, 1.04 + 0.03 * max(len(pairs), 1))
    ax.set_xlabel(f"block of {ac.block} executed episodes")
    ax.set_ylabel(f"score of the block's strategy ({ac.block_eval_episodes} physics episodes)")
    ax.set_title(f"{scenario.name}: " + " vs ".join(summary.get("conditions", ["anytime", "baseline"])))
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_bytes_atomic(path, buf.getvalue())
