"""Arrays that hold no reference: for rows that a compiled loop hands to a kernel once per episode.

Numba counts references to an array with atomic instructions. A view made inside a loop (``m[j, a]``), and every
array a called kernel binds, costs two of them per call; in the learner's playout they were half of its time.
:func:`borrowed` makes, once outside the loop, an array over the same memory with no owner to count: passing it on
costs nothing. It is valid only while the array it borrows from lives, so it is for compiled code only, and only
of memory that an argument of the calling kernel owns (a local array may be freed after its last use). Called
from Python it would return memory nothing keeps alive.

>>> import numpy as np
>>> from numba import njit
>>> third = njit(lambda m: borrowed(m[1])[2])
>>> float(third(np.arange(6.0).reshape(2, 3)))
5.0
"""

from __future__ import annotations

from numba import carray, types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic

from .task import jit


@intrinsic
def _data(typingctx, x):
    """The address of a C-contiguous array's first element; any other layout is refused when the caller compiles
    (a strided view would be read as if it were contiguous)."""
    if not isinstance(x, types.Array) or x.layout != "C":
        raise TypingError(f"borrowed() takes a C-contiguous array, not {x}")

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.bitcast(ary.data, cgutils.voidptr_t)

    return types.voidptr(x), codegen


@jit
def borrowed(x):
    """``x`` (C-contiguous) as an array over the same memory that holds no reference to it."""
    return carray(_data(x), x.shape, x.dtype)
