"""The one way a user's file is read: a regular file only, with a cap on the bytes actually read.

``stat``'s size is 0 for a FIFO or a device, and a sparse file can claim gigabytes it never wrote,
so the cap is on what :func:`read_capped` reads, never on what the file says of itself. A FIFO is
opened without blocking and refused before anything waits on a writer.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import InputError


def read_capped(path: Path | str, cap: int, what: str = "file", error: type[InputError] = InputError) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``cap`` bytes; else a one-line ``error``.

    >>> read_capped("/dev/zero", 10)
    Traceback (most recent call last):
    ...
    anytime_learning.world.errors.InputError: /dev/zero: cannot read: not a regular file (a device, FIFO or socket)
    """
    path = Path(path)
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):  # a device is never even opened (opening one can act)
            kind = "is a folder" if path.is_dir() else "not a regular file (a device, FIFO or socket)"
            raise error(f"{path}: cannot read: {kind}")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise error(f"{path}: cannot read: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{path}: cannot read: is a folder")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{path}: cannot read: not a regular file (a device, FIFO or socket)")
        if st.st_size > cap:  # what it claims already says no; the read below is capped for a file that grows
            raise error(f"{path}: <top>: larger than {_size(cap)}; this is not a {what} of this project")
        chunks, n = [], 0
        while n <= cap:
            b = os.read(fd, min(1 << 20, cap + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > cap:
            raise error(f"{path}: <top>: larger than {_size(cap)}; this is not a {what} of this project")
        return b"".join(chunks)
    except OSError as e:
        raise error(f"{path}: cannot read: {e.strerror}") from None
    finally:
        os.close(fd)


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n} bytes"
