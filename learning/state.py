"""Suspend and resume: the learner's whole state in one ``.npz`` (no pickle).

Population, strengths, ages and activities, the case memory, the hypothesis, the history and
the generator's state all go in; a resumed learner continues exactly as if it had never stopped.
A state file is user input like any other: :func:`load` checks its schema version, the tag of the
configuration it was made for, and every array's shape, type and range before anything reaches
the compiled kernels, and says what is wrong in one line.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..agents.rules import MAX_RULES, SIZES, Strategy, is_finite_number
from ..agents.sensors import N_SENSORS, SPEEDS, TURNS_DEG
from ..world.errors import InputError
from ..world.params import ModelParams, TargetSpeed, TaskParams
from ..world.reading import read_capped
from .config import LearnerConfig
from .samuel import Case, Hypothesis, Learner, LearnerState

_FIELDS = ("lo", "hi", "turn", "speed", "mean", "var", "default", "age", "activity")
FORMAT = 2


class StateError(InputError):
    """A state file that cannot be resumed; ``str(e)`` is the one line a user sees."""


def _pack(prefix: str, strategies: list[Strategy], out: dict[str, np.ndarray]) -> None:
    out[f"{prefix}counts"] = np.array([len(s) for s in strategies], np.int64)
    for f in _FIELDS:
        parts = [getattr(s, f) for s in strategies]
        out[f"{prefix}{f}"] = np.concatenate(parts) if parts else np.zeros(0)
    out[f"{prefix}names"] = np.array([s.name for s in strategies], dtype=str)


def _unpack(prefix: str, z: dict[str, np.ndarray], fail: Any) -> list[Strategy]:
    counts = _array(z, f"{prefix}counts", np.integer, fail)
    if counts.ndim != 1 or (counts < 1).any() or (counts > MAX_RULES).any():
        raise fail(f"{prefix}counts", f"expected 1 to {MAX_RULES} rules per strategy")
    total = int(counts.sum())
    cols = {}
    for f, kind, shape in (("lo", np.integer, (total, N_SENSORS)), ("hi", np.integer, (total, N_SENSORS)),
                           ("turn", np.integer, (total,)), ("speed", np.integer, (total,)),
                           ("mean", np.floating, (total,)), ("var", np.floating, (total,)),
                           ("default", np.bool_, (total,)), ("age", np.integer, (total,)),
                           ("activity", np.floating, (total,))):  # fmt: skip
        a = _array(z, f"{prefix}{f}", kind, fail)
        if a.shape != shape:
            raise fail(f"{prefix}{f}", f"shape {a.shape}, expected {shape}")
        cols[f] = a
    if ((cols["lo"] < 0) | (cols["lo"] >= SIZES) | (cols["hi"] < 0) | (cols["hi"] >= SIZES)).any():
        raise fail(f"{prefix}lo/hi", f"condition bounds outside the sensors' scales {SIZES.tolist()}")
    if ((cols["turn"] < 0) | (cols["turn"] >= len(TURNS_DEG)) | (cols["speed"] < 0) | (cols["speed"] >= len(SPEEDS))).any():
        raise fail(f"{prefix}turn/speed", "action index outside the action set")
    for f in ("mean", "var", "activity"):
        if not np.isfinite(cols[f]).all() or (f == "var" and (cols[f] < 0).any()) or np.abs(cols[f]).max(initial=0) > 1e6:
            raise fail(f"{prefix}{f}", "values must be finite (and var >= 0)")
    if (cols["age"] < 0).any():
        raise fail(f"{prefix}age", "ages must be >= 0")
    names = _array(z, f"{prefix}names", np.str_, fail)
    if names.shape != counts.shape:
        raise fail(f"{prefix}names", "one name per strategy expected")
    bounds = np.concatenate([[0], np.cumsum(counts)])
    return [Strategy(name=str(names[k])[:200], **{f: cols[f][bounds[k] : bounds[k + 1]].copy() for f in _FIELDS})
            for k in range(len(counts))]  # fmt: skip


def _array(z: dict[str, np.ndarray], key: str, kind: type, fail: Any) -> np.ndarray:
    if key not in z:
        raise fail(key, "missing")
    a = z[key]
    if not np.issubdtype(a.dtype, kind) and not (kind is np.floating and a.size == 0):
        raise fail(key, f"dtype {a.dtype}, expected {kind.__name__}")
    return a


def _numbers(z: dict[str, np.ndarray], key: str, default: np.ndarray | None, fail: Any) -> np.ndarray | None:
    """An optional array of real numbers (integers, floats or booleans read as numbers)."""
    if key not in z:
        return default
    a = z[key]
    if a.dtype.kind not in "fiu":
        raise fail(key, f"dtype {a.dtype}, expected numbers")
    return a.astype(np.float64)


def dumps(learner: Learner, tag: str = "") -> bytes:
    """The state as the bytes of an ``.npz`` file (write them atomically). ``tag`` names the
    configuration the learner runs under; :func:`load` refuses a state made under another."""
    arrays: dict[str, np.ndarray] = {}
    st = learner.state
    _pack("pop_", st.population, arrays)
    _pack("case_", [c.strategy for c in st.cases], arrays)
    arrays["case_keys"] = np.array([c.key for c in st.cases], float).reshape(len(st.cases), 3)
    arrays["case_scores"] = np.array([c.score for c in st.cases], float)
    h, b = st.hypothesis, st.best
    _pack("hyp_", [h.strategy] if h else [], arrays)
    _pack("best_", [b.strategy] if b else [], arrays)
    if st.fitness is not None:
        arrays["fitness"] = st.fitness
    meta = {
        "format": FORMAT,
        "tag": tag,
        "generation": st.generation,
        "epoch": st.epoch,
        "target": [learner.target.mean, learner.target.sd],
        "target_max_turn_deg": learner.task.target_max_turn_deg,
        "rng": learner.rng.bit_generator.state,
        "hypothesis": {"score": h.score, "generation": h.generation} if h else None,
        "best": {"score": b.score, "generation": b.generation} if b else None,
        "history": st.history,
        "baseline": st.baseline,
    }
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def load(path: Path, config: LearnerConfig, task: TaskParams, model: ModelParams, tag: str = "") -> Learner:
    """A learner from a saved state; the configuration comes from the scenario, as before."""
    path = Path(path)

    def fail(key: str, msg: str) -> StateError:
        return StateError(f"{path}: {key}: {msg}")

    z = _read(path, config, fail)
    meta = _meta(z, tag, fail)
    gen, epoch, tgt, turn = meta["generation"], meta["epoch"], meta["target"], meta["target_max_turn_deg"]
    rng = np.random.Generator(np.random.PCG64())
    try:
        rng.bit_generator.state = meta["rng"]
    except (KeyError, TypeError, ValueError):
        raise fail("meta.rng", "not the state of a PCG64 generator") from None
    population, hyp, best = _hypotheses(z, meta, config, fail)
    h_meta, b_meta = meta.get("hypothesis"), meta.get("best")
    cases, keys, scores = _cases(z, fail)
    fitness = _numbers(z, "fitness", None, fail)
    if fitness is not None and (fitness.shape != (len(population),) or not np.isfinite(fitness).all()):
        raise fail("fitness", "expected one finite fitness per strategy")
    base = meta.get("baseline")
    if base is not None and not is_finite_number(base):
        raise fail("meta.baseline", "expected a finite number or null")
    if not isinstance(meta.get("history"), list):
        raise fail("meta.history", "expected a list")
    return Learner(
        config=config,
        task=replace(task, target_max_turn_deg=float(turn)),
        target=TargetSpeed(*(float(x) for x in tgt)),
        model=model,
        rng=rng,
        state=LearnerState(
            population=population,
            generation=gen,
            epoch=epoch,
            cases=[Case(k, s, float(sc)) for k, s, sc in zip(keys, cases, scores, strict=True)],
            hypothesis=Hypothesis(hyp[0], float(h_meta["score"]), int(h_meta["generation"])) if hyp else None,
            history=meta["history"],
            fitness=fitness,
            baseline=base,
            best=Hypothesis(best[0], float(b_meta["score"]), int(b_meta["generation"])) if best else None,
        ),
    )


def _read(path: Path, config: LearnerConfig, fail: Any) -> dict[str, np.ndarray]:
    """The state file's arrays, its members and their declared sizes checked before numpy reads them."""
    cap = _cap(config)
    data = read_capped(path, cap, "learner state", StateError)
    try:
        _check_members(data, cap, fail)
        with np.load(io.BytesIO(data), allow_pickle=False) as f:
            z = {k: f[k] for k in f.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zipfile.LargeZipFile) as e:
        if isinstance(e, StateError):
            raise
        raise StateError(f"{path}: not a learner state ({type(e).__name__}); remove it or start a new --out") from None
    return z


def _meta(z: dict[str, np.ndarray], tag: str, fail: Any) -> dict:
    """The state's header, checked: its format and tag, the generation and epoch, the target's speed and turn."""
    try:
        meta = json.loads(str(z["meta"]))
    except (KeyError, ValueError):
        raise fail("meta", "missing or not JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = str(meta.get("format") if isinstance(meta, dict) else meta)[:20]
        raise fail("meta.format", f"{found}; this version reads {FORMAT}")
    if meta.get("tag") != tag:
        raise fail("meta.tag", "made for another scenario, seed or configuration; use a new --out (or remove the state)")
    gen, epoch = meta.get("generation"), meta.get("epoch")
    if not (isinstance(gen, int) and 0 <= gen <= 10_000_000 and isinstance(epoch, int) and 0 <= epoch <= gen + 1):
        raise fail("meta.generation", "expected whole numbers 0 <= epoch <= generation <= 10,000,000")
    tgt = meta.get("target")
    if not (isinstance(tgt, list) and len(tgt) == 2 and all(is_finite_number(x) and 0 <= x <= 2000 for x in tgt)):
        raise fail("meta.target", "expected [mean, sd], finite and in [0, 2000]")
    turn = meta.get("target_max_turn_deg")
    if not (is_finite_number(turn) and 0 <= turn <= 180):
        raise fail("meta.target_max_turn_deg", "expected a number in [0, 180]")
    return meta


def _hypotheses(z: dict[str, np.ndarray], meta: dict, config: LearnerConfig,
                fail: Any) -> tuple[list[Strategy], list[Strategy], list[Strategy]]:  # fmt: skip
    """The population, and the hypothesis and the best one (each a list of none or one), checked against the header."""
    population = _unpack("pop_", z, fail)
    if len(population) != config.population:
        raise fail("pop_counts", f"{len(population)} strategies; the configuration has population {config.population}")
    hyp = _unpack("hyp_", z, fail) if len(z.get("hyp_counts", [])) else []
    h_meta = meta.get("hypothesis")
    if bool(hyp) != bool(h_meta) or (h_meta and not _scored(h_meta)):
        raise fail("meta.hypothesis", "does not match the stored hypothesis")
    best = _unpack("best_", z, fail) if len(z.get("best_counts", [])) else []
    b_meta = meta.get("best")
    if bool(best) != bool(b_meta) or (b_meta and not _scored(b_meta)):
        raise fail("meta.best", "does not match the stored best hypothesis")
    return population, hyp, best


def _cases(z: dict[str, np.ndarray], fail: Any) -> tuple[list[Strategy], np.ndarray, np.ndarray]:
    """The case memory: its strategies, and their keys and scores, checked to match them."""
    cases = _unpack("case_", z, fail) if len(z.get("case_counts", [])) else []
    keys = _numbers(z, "case_keys", np.zeros((0, 3)), fail)
    scores = _numbers(z, "case_scores", np.zeros(0), fail)
    shapes_ok = keys.shape == (len(cases), 3) and scores.shape == (len(cases),)
    if not shapes_ok or not np.isfinite(keys).all() or not np.isfinite(scores).all():
        raise fail("case_keys", "the case memory's keys and scores do not match its strategies")
    return cases, keys, scores


MEMBERS = frozenset(
    [f"{p}{f}" for p in ("pop_", "case_", "hyp_", "best_") for f in (*_FIELDS, "counts", "names")]
    + ["case_keys", "case_scores", "fitness", "meta"]
)


def _cap(config: LearnerConfig) -> int:
    """The most bytes a state of this configuration can hold: its population and as many cases
    again three times over, each of the most rules, plus 64 MiB of history."""
    per_rule = 2 * N_SENSORS * 8 + len(_FIELDS) * 8
    return (64 << 20) + 4 * (config.population + 2) * MAX_RULES * per_rule


def _check_members(data: bytes, cap: int, fail: Any) -> None:
    """Refuse a member this format does not write, or arrays whose declared sizes pass ``cap``,
    before numpy allocates them (a header can claim any shape)."""
    total = 0
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for info in zf.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in MEMBERS:
                raise fail(short_name(info.filename), "not a member of a learner state")
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version not in ((1, 0), (2, 0)):
                    raise fail(name, f"npy format {version}; a learner state is written in 1.0")
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shape, _order, dtype = read(f)
            n = int(np.prod(shape, dtype=object)) * dtype.itemsize
            total += max(n, info.file_size)
            if dtype.hasobject or total > cap:
                raise fail(name, f"declares {total / 2**20:.0f} MiB of arrays; a state of this population holds at most "
                                 f"{cap / 2**20:.0f} MiB")  # fmt: skip


def short_name(name: str) -> str:
    return name if len(name) <= 40 else name[:37] + "..."


def _scored(meta: Any) -> bool:
    """A hypothesis header: a finite score and a whole generation."""
    return isinstance(meta, dict) and is_finite_number(meta.get("score")) and isinstance(meta.get("generation"), int)
