"""Files a command writes: atomically (a crashed or interrupted run never leaves a half-written
file that looks complete), as strict JSON, and only into an output folder it holds.

An output folder is claimed with :func:`claim`: a lock makes a second process on the same folder
stop at once, naming the holder; a manifest records what the project wrote there, so a folder
holding anyone else's files (even under the same names) is refused unless ``--force`` is given.
An owner file records which command, with which settings, wrote those results: another command, or the
same one with other settings, would mix its results with theirs or replace them, and is refused too
unless ``--force`` is given. The same command with the same settings may write again (it resumes or
replaces its own results).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..config.schema import ConfigError

LOCK = ".anytime.lock"
MANIFEST = ".anytime-manifest.json"
MANIFEST_LOCK = ".anytime-manifest.lock"
OWNER = ".anytime-owner.json"


def write_bytes_atomic(path: Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes files private; results are for everyone
        _note(path)  # before the file appears: a kill in between leaves no file the manifest does not know
        os.replace(tmp, path)
    except OSError as e:  # a full disk, say: name the file it was writing
        Path(tmp).unlink(missing_ok=True)
        if e.filename is not None and Path(str(e.filename)).name == MANIFEST:
            raise  # the manifest's own error names it
        raise OSError(e.errno, f"cannot write ({e.strerror or e}); nothing was left behind", str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode())


def strict(obj: Any) -> Any:
    """``obj`` with every NaN or infinity replaced by None, so that it is JSON (not JavaScript)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):  # a typed result, as the file's object
        return {f.name: strict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def dumps(obj: Any, **kw: Any) -> str:
    return json.dumps(strict(obj), allow_nan=False, **kw)


def write_json_atomic(path: Path, obj: Any) -> None:
    write_text_atomic(path, dumps(obj, indent=2, sort_keys=False) + "\n")


def temp_path(dest: Path) -> Path:
    """A fresh, unguessable temporary file beside ``dest`` (created empty, never a planted link)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp")
    os.close(fd)
    return Path(tmp)


def finish(tmp: Path, dest: Path) -> None:
    """Move a finished temporary file into place and note it in the folder's manifest."""
    os.chmod(tmp, 0o644)
    _note(dest)
    os.replace(tmp, dest)


# ---------------------------------------------------------------- output folders

_claimed: dict[Path, set[str]] = {}  # folder -> names in its manifest (this process holds the lock)
_locks: dict[Path, int] = {}  # folder -> the descriptor holding its lock
_owners: dict[Path, dict[str, Any]] = {}  # claimed folder -> its owner, recorded before the first result appears


def release_inherited() -> None:
    """In a forked worker: close the copies of the parent's lock descriptors. A lock is held while any
    copy is open, so a worker that outlived its parent would otherwise keep the folder locked."""
    for fd in _locks.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _locks.clear()


def note(path: Path) -> None:
    """Record in the claimed folder's manifest a file another process wrote there for this command."""
    _note(path)


def _note(path: Path) -> None:
    """Add ``path`` to the manifest of the claimed folder it lies in (if any)."""
    path = Path(path).resolve()
    for root, names in _claimed.items():
        if root == path.parent or root in path.parents:
            if root in _owners:  # before the result: a command killed after it leaves its owner behind
                _save_owner(root, _owners.pop(root))
            rel = str(path.relative_to(root))
            if rel not in names:
                names.add(rel)
                fd = os.open(root / MANIFEST_LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
                try:  # workers note files too: merge with what is on disk, never overwrite it
                    fcntl.flock(fd, fcntl.LOCK_EX)
                    names |= _manifest(root)
                    _save_manifest(root, names)
                finally:
                    os.close(fd)
            return


def _save_manifest(root: Path, names: set[str]) -> None:
    _replace_unnoted(root / MANIFEST, json.dumps(sorted(names)))


def _replace_unnoted(path: Path, text: str) -> None:
    """``path`` written atomically, and not noted in the manifest: the folder's own bookkeeping."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(e.errno, f"cannot write ({e.strerror or e}); nothing was left behind", str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def claim(out: Path, force: bool = False, owner: dict[str, Any] | None = None) -> Iterator[Path]:
    """Hold ``out`` for one command: create it, lock it, refuse foreign files and the results of another command or
    other settings (unless ``force``). ``owner`` ({"command": ..., "settings": {...}}, JSON) is recorded once the
    command writes a result there."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} is a file, not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"--out: cannot create {out}: {e.strerror}") from None
    root = out.resolve()
    try:
        fd = os.open(root / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as e:
        raise ConfigError(f"--out: cannot lock {out}: {e.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 64).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        alive = not holder.isdigit() or _alive(int(holder))
        why = f"pid {holder}" if alive else f"workers left behind by pid {holder}, which has died; stop them"
        raise ConfigError(f"--out: {out} is in use by another anytime process ({why}); wait for it or choose "
                          f"another folder") from None  # fmt: skip
    try:
        try:
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
        except OSError as e:
            raise ConfigError(f"--out: cannot write its lock {root / LOCK}: {e.strerror}") from None
        for stale in root.rglob(".*.tmp"):  # temporaries of a run that died; the lock says none is in use
            stale.unlink(missing_ok=True)
        names = _manifest(root)
        foreign = sorted(_foreign(root, names))
        if foreign and not force:
            raise ConfigError(f"--out: {out} holds files this project did not write ({', '.join(foreign[:3])}"
                              f"{', ...' if len(foreign) > 3 else ''}); choose an empty folder or pass --force")  # fmt: skip
        if owner is not None and names and not force:
            _check_owner(out, _owner_of(root), owner)
        _claimed[root] = names | set(foreign)  # with --force the user has handed them over
        _locks[root] = fd
        if owner is not None:
            _owners[root] = owner
        yield out
    finally:
        _claimed.pop(root, None)
        _locks.pop(root, None)
        _owners.pop(root, None)
        if created and [p.name for p in root.iterdir()] == [LOCK]:  # a command that wrote nothing leaves no folder
            (root / LOCK).unlink(missing_ok=True)
            os.close(fd)
            with contextlib.suppress(OSError):
                root.rmdir()
        else:
            os.close(fd)  # releases the lock


def _owner_of(root: Path) -> dict[str, Any] | None:
    """Who wrote the results in ``root`` (``None``: unknown, e.g. results from before owners were recorded)."""
    try:
        data = json.loads((root / OWNER).read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(data, dict) and isinstance(data.get("command"), str) and isinstance(data.get("settings"), dict)
    return data if ok else None


def _check_owner(out: Path, held: dict[str, Any] | None, owner: dict[str, Any]) -> None:
    """Refuse to write ``owner``'s results beside (or over) those of another command or other settings."""
    hint = "; choose another folder or pass --force to write there anyway"
    if held is None:
        raise ConfigError(f"--out: {out} holds results whose command and settings are not recorded (written before "
                          f"this version recorded them){hint}")  # fmt: skip
    owner = json.loads(json.dumps(owner))  # as it reads back from its file (tuples as lists)
    if held == owner:
        return
    if held["command"] != owner["command"]:
        raise ConfigError(f"--out: {out} holds the results of `anytime {held['command']}`, not "
                          f"`anytime {owner['command']}`{hint}")  # fmt: skip
    old, new = held["settings"], owner["settings"]
    key = next((k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)), "settings")
    what = ("another scenario (its resolved content differs)" if key == "scenario_digest" else
            f"{key} {_shown(old.get(key))}, not {_shown(new.get(key))}")  # fmt: skip
    raise ConfigError(f"--out: {out} holds the results of `anytime {owner['command']}` with {what}{hint}")


def _shown(v: Any) -> str:
    return "unset" if v is None else (repr(v) if isinstance(v, str) else json.dumps(v))


def _save_owner(root: Path, owner: dict[str, Any]) -> None:
    _replace_unnoted(root / OWNER, json.dumps(owner, sort_keys=True))


def results_folder(path: Path) -> Path | None:
    """The folder a command claimed that ``path`` lies in (one with a manifest), if any: a file written there by
    anything but that folder's command would replace or mix with its results."""
    for d in Path(path).resolve().parents:
        if (d / MANIFEST).is_file():
            return d
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def tie_to_parent(parent: int) -> None:
    """A worker process's initializer: die when ``parent`` does (Linux's parent-death signal), and let go
    of the parent's folder locks. A worker whose parent is already gone exits at once. An interrupt (Ctrl-C
    reaches the whole process group) ends a worker without a traceback: the parent says it in one line."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, _interrupted)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)
    release_inherited()


def _interrupted(signum: int, frame: object) -> None:
    os._exit(128 + signum)  # nothing half-written stays: results are renamed into place, and a claim clears temporaries


def _manifest(root: Path) -> set[str]:
    try:
        data = json.loads((root / MANIFEST).read_text())
        return {str(x) for x in data} if isinstance(data, list) else set()
    except (OSError, ValueError):
        return set()


def _foreign(root: Path, names: set[str]) -> list[str]:
    """Files under ``root`` that are not in its manifest (our lock, manifest and temporaries aside)."""
    out = []
    for dirpath, dirs, filenames in os.walk(root):
        nested = [d for d in dirs if (Path(dirpath) / d / MANIFEST).is_file()]
        for d in nested:  # a folder another command claimed (a study beside its comparison): its own manifest says
            sub = Path(dirpath) / d
            out += [str((sub / f).relative_to(root)) for f in _foreign(sub, _manifest(sub))]
        dirs[:] = [d for d in dirs if d not in nested]
        for f in filenames:
            rel = str((Path(dirpath) / f).relative_to(root))
            if rel in (LOCK, MANIFEST, MANIFEST_LOCK, OWNER) or (f.startswith(".") and f.endswith(".tmp")) or rel in names:
                continue
            out.append(rel)
        if len(out) > 50:
            break
    return out


def require_memory(nbytes: float, what: str) -> None:
    """Refuse, in one line, an allocation that would not fit in half of this machine's free memory."""
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return
    if nbytes > 0.5 * free:
        raise ConfigError(f"{what}: needs about {nbytes / 2**30:.1f} GiB; this machine has {free / 2**30:.1f} GiB free")
