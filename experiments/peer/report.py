"""The peer benchmark's files: peer.json, curve.csv (one row per scoring) and peer.png."""

from __future__ import annotations

import io
from pathlib import Path

from matplotlib.figure import Figure

from ..config.scenario import Scenario, dump
from ..runtime.files import write_bytes_atomic, write_json_atomic, write_text_atomic

COLORS = {"ppo": "tab:orange", "samuel": "tab:blue"}
NAMES = {"ppo": "PPO", "samuel": "SAMUEL"}


def curves(result: dict) -> list[tuple[str, str, list[dict]]]:
    """(learner, phase, curve) for every curve in a peer result."""
    out = [(k, "learn", result[k]["curve"]) for k in ("ppo", "samuel") if k in result]
    rec = result.get("recovery") or {}
    return out + [(k, "recover", rec[k]["curve"]) for k in ("ppo", "samuel") if k in rec]


def csv_text(result: dict) -> str:
    rows = ["learner,phase,train_s,timesteps,generation,model,physics"]
    for who, ph, curve in curves(result):
        rows += [f"{who},{ph},{c['train_s']:.3f},{c['timesteps']},{c.get('generation', '')},{c['model']},{c['physics']}"
                 for c in curve]  # fmt: skip
    return "\n".join(rows) + "\n"


def figure(result: dict, path: Path) -> None:
    fig = Figure(figsize=(15, 4.2), dpi=110)
    axes = fig.subplots(1, 3)
    for who, ph, curve in curves(result):
        t = [c["train_s"] for c in curve]
        y = [c["physics"] for c in curve]
        kw = {"color": COLORS[who], "marker": ".", "ms": 4}
        if ph == "learn":
            axes[0].plot(t, y, label=NAMES[who], **kw)
            axes[1].plot([max(c["timesteps"], 1) for c in curve], y, label=NAMES[who], **kw)
        else:
            axes[2].plot(t, y, label=f"{NAMES[who]} ({'fine-tune' if who == 'ppo' else 'restart'})", **kw)
    for ax in axes:
        for level in result.get("levels", []):
            ax.axhline(level, color="gray", lw=0.5, ls=":")
        ax.set_ylim(0, 1.02)
        ax.set_ylabel("physics payoff (1000 episodes)")
        if ax.get_legend_handles_labels()[0]:  # the recovery panel is empty with --recover-s 0
            ax.legend(loc="lower right", fontsize=8)
    made = result.get("model", "calibrate")
    world = "physics" if made == "physics" else "model"
    axes[0].set_xlabel("learning seconds, in the physics world itself" if world == "physics"
                       else f"learning seconds (both include making the {made} model)")  # fmt: skip
    axes[1].set_xlabel(f"{world} env-steps played (log)")
    axes[1].set_xscale("log")
    rec = result.get("recovery")
    axes[2].set_xlabel(f"seconds after the target moves to ({rec['target'][0]:g}, {rec['target'][1]:g})" if rec else "")
    axes[0].set_title(f"learning {'in physics' if world == 'physics' else 'on the model'}, {result['budget_s']:g} s each")
    axes[1].set_title("the same, against steps")
    axes[2].set_title("recovery" if rec else "recovery: not run")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_bytes_atomic(path, buf.getvalue())


def write(out: Path, result: dict, scenario: Scenario) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "config.yaml", dump(scenario))
    write_text_atomic(out / "curve.csv", csv_text(result))
    figure(result, out / "peer.png")
    write_json_atomic(out / "peer.json", result)  # last: its presence means complete
