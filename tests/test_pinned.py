"""A short run pinned: the same scenario and seed give these results, so a change that is meant to leave
behaviour alone (a restructuring, a faster kernel) is checked to do so. Numbers are compared at 9 decimals:
what the run decides (restarts, adoptions, the learned rules) exactly. It pins the physics world, the playout,
SAMUEL, the execution system and the paper's monitor; the model monitor and the calibration are left out on
purpose: their least-squares fits go through BLAS, whose kernels (and so the last bits) differ between CPUs.

When a change is meant to move results, regenerate the file with ``ANYTIME_PIN=write`` and say why in the
commit; the reference studies then need rerunning.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

GOLDEN = Path(__file__).parent / "golden" / "pinned.json"


def _anytime(*args: str) -> None:
    exe = os.path.join(os.path.dirname(sys.executable), "anytime")
    r = subprocess.run([exe, *args], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]


def _rounded(x):
    if isinstance(x, float):
        return round(x, 9)
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items() if not k.endswith("_s") and k not in ("seconds", "model_check_share")}
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    return x


def _pinned(tmp_path: Path) -> dict:
    _anytime("run", "table1", "--quick", "--no-record", "--conditions", "anytime,baseline", "--out", str(tmp_path / "t1"))
    _anytime("learn", "--generations", "60", "--seed", "3", "--model", "plain", "--out", str(tmp_path / "learn"), "--quiet")
    r = json.loads((tmp_path / "t1" / "results.json").read_text())
    keep = ("blocks", "segments", "restarts", "adoptions", "model_fits", "disagreements", "performance_checks")
    learn = tmp_path / "learn"
    return _rounded({
        "table1_quick": {k: r[k] for k in keep},
        "learn_curve": (learn / "curve.csv").read_text().splitlines(),
        "learn_best": (learn / "best.yaml").read_text().splitlines(),
    })  # fmt: skip


def test_a_short_run_gives_the_pinned_results(tmp_path: Path) -> None:
    got = _pinned(tmp_path)
    if os.environ.get("ANYTIME_PIN") == "write":
        GOLDEN.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
        pytest.skip("pinned results written")
    want = json.loads(GOLDEN.read_text())
    for key in want:
        if key == "table1_quick":
            for part in want[key]:
                assert got[key][part] == want[key][part], f"table1 --quick: {part} moved"
        else:
            assert got[key] == want[key], f"{key} moved"
