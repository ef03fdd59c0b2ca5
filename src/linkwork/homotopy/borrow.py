"""Borrowed views for the compiled tracker: a tuple of arrays whose reference counts cost nothing.

Numba counts references to every array: binding a tuple of arrays to a function's argument takes one
count per member (an atomic increment, another to drop it), so each call of the tracker's inner functions
with its 38 tables and 15 work arrays cost about 0.2 µs — half an evaluation of a Stewart–Gough system.
:func:`borrow` returns the same arrays without their memory-info pointer: counting a null pointer is a
no-op.  The caller keeps the owning tuple alive for as long as the borrowed one is used (the tracker
borrows its arguments, which its caller owns) and never returns or stores a borrowed array.

>>> import numba, numpy as np
>>> @numba.njit
... def total(tup):
...     b = borrow(tup)
...     return b[0].sum() + b[1].sum()
>>> float(total((np.ones(3), np.arange(4.0))))
9.0
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrow"]


@intrinsic
def borrow(typingctx, tup):
    """``tup`` (a tuple) with each array member's meminfo set to null (other members as they are)."""
    def codegen(context, builder, signature, args):
        out = args[0]
        for i, ty in enumerate(tup):
            if isinstance(ty, types.Array):
                a = context.make_array(ty)(context, builder, value=builder.extract_value(args[0], i))
                a.meminfo = cgutils.get_null_value(a.meminfo.type)
                out = builder.insert_value(out, a._getvalue(), i)
        return out
    return tup(tup), codegen
