"""Arrays that hold no reference: for rows that a compiled loop hands to a kernel once per episode.

Numba counts references to an array with atomic instructions. A view made inside a loop (``m[j, a]``), and every
array a called kernel binds, costs two of them per call; in the learner's playout they were half of its time.
:func:`borrowed` makes, once outside the loop, an array over the same memory with no owner to count: passing it on
costs nothing. It is valid only while the array it borrows from lives, so it never leaves the kernel that made it.

>>> import numpy as np
>>> m = np.arange(6.0).reshape(2, 3)
>>> float(borrowed(m[1])[2])
5.0
"""

from __future__ import annotations

from numba import carray, types
from numba.core import cgutils
from numba.extending import intrinsic

from .task import jit


@intrinsic
def _void_pointer(typingctx, address):
    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@jit
def borrowed(x):
    """``x`` (C-contiguous) as an array over the same memory that holds no reference to it."""
    return carray(_void_pointer(x.ctypes.data), x.shape, x.dtype)
