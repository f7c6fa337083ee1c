"""Chipmunk's bodies and step, reached from compiled code, so the sub-steps of a decision run without Python.

``pymunk.batch`` copies every body's state through an iterator callback per field, twice per sub-step;
for a large batch that costs more than ``space.step`` itself. Here the bodies' force, torque and state
are read and written in place, at the offsets of Chipmunk 7's ``cpBody`` (pymunk keeps the struct
opaque), and ``cpSpaceStep`` is called through its address. The offsets are not trusted: ``layout()``
writes through them and reads back through Pymunk's own API, and any mismatch (another Pymunk build,
another platform) means ``None``, and the physics world keeps the batch path. Addresses are run-time
arguments, never constants in compiled code, so the kernels cache safely across processes. (Numba's cache
of a kernel watches only the kernel's own file: after editing this one, clear ``__pycache__``.)
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import cache

import numpy as np
import pymunk
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .task import jit

# Chipmunk 7's cpBody (chipmunk_structs.h; Pymunk 7 builds its Munk2D fork of it): velocity_func,
# position_func, m, m_inv, i, i_inv, cog, p, then these. The transform is (a, b, c, d, tx, ty); the position
# getter maps the origin through it.
CHIPMUNK7_OFFSETS = {"v": 80, "f": 96, "a": 112, "w": 120, "t": 128, "transform": 136}
WIDTHS = {"v": 16, "f": 16, "a": 8, "w": 8, "t": 8, "transform": 48}  # bytes of each field


@dataclass(frozen=True)
class Layout:
    """Where a body's fields sit (bytes from the ``cpBody`` pointer), and the address of ``cpSpaceStep``."""

    v: int
    f: int
    a: int
    w: int
    t: int
    transform: int
    step: int


def address(cdata: object) -> int:
    """The address a cffi pointer holds, as a Python int."""
    from pymunk._chipmunk import ffi

    return int(ffi.cast("uintptr_t", cdata))


@cache
def layout() -> Layout | None:
    """Chipmunk 7's offsets, if a round trip through Pymunk's API confirms each of them here."""
    if sys.maxsize < 2**62:  # addresses are carried as int64
        return None
    try:
        from pymunk._chipmunk import ffi, lib

        step = address(ffi.addressof(lib, "cpSpaceStep"))
    except (ImportError, AttributeError, TypeError):
        return None
    return layout_checked(CHIPMUNK7_OFFSETS, step)


def layout_checked(offsets: dict[str, int], step: int) -> Layout | None:
    """``Layout(**offsets)`` if the fields read here are what Pymunk's getters return, and the fields written
    here are what its getters then see; else ``None``."""

    if set(offsets) != set(CHIPMUNK7_OFFSETS) or any(off < 0 or off % 8 for off in offsets.values()):
        return None
    body = pymunk.Body(2.0, 3.0)
    raw = _raw(body, max(off + WIDTHS[k] for k, off in offsets.items()))
    at = lambda k: raw[offsets[k] : offsets[k] + WIDTHS[k]].view(np.float64)
    body.position, body.velocity, body.angle, body.angular_velocity = (1.5, -2.25), (3.125, -4.5), 0.875, -7.25
    tr = at("transform")
    read = {
        "position": (position(tr[0], tr[2], tr[4]), position(tr[1], tr[3], tr[5])),
        "velocity": tuple(at("v")),
        "angle": at("a")[0],
        "angular_velocity": at("w")[0],
    }
    if any(np.any(np.asarray(getattr(body, k), dtype=float) != np.asarray(v)) for k, v in read.items()):
        return None
    at("f")[:], at("t")[:] = (5.75, -6.5), 8.5  # what the direct path writes
    if tuple(body.force) != (5.75, -6.5) or body.torque != 8.5:
        return None
    return Layout(step=step, **offsets)


def _raw(body: pymunk.Body, size: int) -> np.ndarray:
    """The first ``size`` bytes of a body's ``cpBody``, in place."""
    from pymunk._chipmunk import ffi

    return np.frombuffer(ffi.buffer(ffi.cast("char *", body._body), size), dtype=np.uint8)


@cache
def rotation_kept() -> bool:
    """Whether a body's transform after ``cpSpaceStep`` holds the cosine and sine of its angle exactly as the
    compiled kernels compute them (Chipmunk sets it from the new angle with the same libm): then a sub-step
    reads its frame from the transform instead of computing it again. Checked on angles across a turn, near 0
    and the quarter turns, and far out (a body's angle is not wrapped), each stepped a few times."""
    if layout() is None:
        return False
    start = np.concatenate([np.linspace(-np.pi, np.pi, 49), [1e-9, -1e-9, 1e-3, np.pi / 2, -np.pi / 2, 3 * np.pi / 2],
                            [-7.5, 40.0, -1e3, 1e3 + 0.3, 1e5, -1e5 - 0.7, 1e6]])  # fmt: skip
    space = pymunk.Space()
    bodies = [pymunk.Body(1.0, 1.0) for _ in start]
    space.add(*bodies)
    for k, (b, a) in enumerate(zip(bodies, start, strict=True)):
        b.angle, b.angular_velocity = float(a), (k % 7 - 3) * 0.61
    off = CHIPMUNK7_OFFSETS["transform"]
    for _ in range(4):
        space.step(0.37)
        for b in bodies:
            if tuple(_raw(b, off + 16)[off:].view(np.float64)) != cos_sin(b.angle):
                return False
    return True


@jit
def cos_sin(a: float) -> tuple[float, float]:
    """The frame of angle ``a``, as every kernel computes it."""
    return np.cos(a), np.sin(a)


@jit
def position(a: float, c: float, tx: float) -> float:
    """One coordinate of ``cpBodyGetPosition``: the origin through the body's transform, as Chipmunk computes it."""
    return a * 0.0 + c * 0.0 + tx


@intrinsic
def load(typingctx, addr):
    """The float64 at an address."""
    if not isinstance(addr, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        return builder.load(builder.inttoptr(args[0], ir.DoubleType().as_pointer()))

    return types.float64(addr), codegen


@intrinsic
def store(typingctx, addr, value):
    """Write a float64 at an address."""
    if not isinstance(addr, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        val = context.cast(builder, args[1], sig.args[1], types.float64)
        builder.store(val, builder.inttoptr(args[0], ir.DoubleType().as_pointer()))
        return context.get_dummy_value()

    return types.void(addr, value), codegen


@intrinsic
def space_step(typingctx, fn, space, dt):
    """Call ``cpSpaceStep(space, dt)`` through its address ``fn``."""
    if not (isinstance(fn, types.Integer) and isinstance(space, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer(), ir.DoubleType()])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        dt = context.cast(builder, args[2], sig.args[2], types.float64)
        builder.call(f, [builder.inttoptr(args[1], ir.IntType(8).as_pointer()), dt])
        return context.get_dummy_value()

    return types.void(fn, space, dt), codegen
