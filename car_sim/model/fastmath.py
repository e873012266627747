"""Small numpy helpers that avoid per-call overhead in the per-tick loop.

``np.clip`` goes through several Python wrapper layers (~3 us a call on
small arrays); two ufunc calls do the same in well under 1 us.  Likewise
``np.cross`` and ``np.linalg.norm`` handle any axis at a cost far above the
arithmetic for a few hundred 3-vectors.  Each helper does the very same
floating-point operations in the same order as the numpy function it
replaces, so results are bit-identical.
"""

from __future__ import annotations

import numpy as np

_max = np.maximum
_min = np.minimum


def clip(x, lo, hi):
    """``min(max(x, lo), hi)`` elementwise (same result as ``np.clip``)."""
    return _min(_max(x, lo), hi)


def cross(a, b):
    """Row-wise cross product of (N, 3) arrays, as ``np.cross(a, b)``."""
    a0, a1, a2 = a.T
    b0, b1, b2 = b.T
    out = np.empty((len(a), 3))
    o0, o1, o2 = out.T
    np.subtract(a1 * b2, a2 * b1, out=o0)
    np.subtract(a2 * b0, a0 * b2, out=o1)
    np.subtract(a0 * b1, a1 * b0, out=o2)
    return out


def row_norm(a):
    """Euclidean norm of each row of an (N, 3) array, as
    ``np.linalg.norm(a, axis=1)`` (squares summed left to right)."""
    a0, a1, a2 = a.T
    return np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
