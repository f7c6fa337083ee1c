"""Who writes an output folder: a command and the settings its results depend on (``files.claim`` compares them).

The same settings given in another form name the same owner: a scenario or a model file by its content, whatever
path or name it came under; a study folder that ``compare`` reads by its place relative to the output folder;
defaults resolved. How a command runs (workers, threads, recordings) and what it resumes or extends in place
(``learn``'s generations, ``run``'s seeds) are not settings.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..config.scenario import Scenario


def owner(command: str, scenario: Scenario | None = None, **settings: Any) -> dict[str, Any]:
    """``{"command": ..., "settings": {...}}`` for :func:`files.claim`; settings that are None are left out."""
    out = {k: v for k, v in settings.items() if v is not None}
    if scenario is not None:
        from ..config.scenario import dump

        out["scenario_digest"] = _digest(dump(scenario).encode())
    return {"command": command, "settings": out}


def file_key(path: str | Path | None) -> str | None:
    """A file named by a setting, by its content (by its resolved path where it cannot be read: reading it
    fails later, with its own one-line error)."""
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            return "sha256:" + _digest(f.read(1 << 22))
    except OSError:
        return str(Path(path).resolve())


def require_file_or_name(flag: str, spec: str, names: str) -> None:
    """A flag that takes a name or a file: a value that is neither is refused, listing the names (``names``)."""
    if not os.path.lexists(spec):
        from ..config.schema import ConfigError

        raise ConfigError(f"{flag}: {spec!r} is no file, and not a name; allowed: {names}")


def calibration_episodes(model: str, given: int | None) -> int | None:
    """How many physics episodes the calibration logs, where it calibrates (its default resolved)."""
    if model != "calibrate":
        return None
    from ...monitor.config import CALIBRATION_EPISODES

    return CALIBRATION_EPISODES if given is None else given


def learn_owner(scenario: Scenario, seed: int, model: str, given_episodes: int | None) -> dict[str, Any]:
    """Who a ``learn`` is, for the command and the API alike."""
    return owner("learn", scenario, seed=seed, model=model_key(model),
                 calibration_episodes=calibration_episodes(model, given_episodes))  # fmt: skip


def model_key(spec: str | Path | None) -> str | None:
    """``--model``: a name (``calibrate``, ``plain``, ``physics``) as it is, a file by its content."""
    return spec if spec in (None, "calibrate", "plain", "physics") else file_key(spec)


def place_key(path: str | Path, out: str | Path) -> str:
    """A study ``compare`` reads, by where its ``results.json`` lies relative to the output folder."""
    p = Path(path)
    p = (p / "results.json" if p.is_dir() else p).resolve()
    return os.path.relpath(p, Path(out).resolve())


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]
