"""Small numpy helpers that avoid per-call overhead in the per-tick loop.

``np.clip`` goes through several Python wrapper layers (~3 us a call on
small arrays); two ufunc calls do the same in well under 1 us.
"""

from __future__ import annotations

import numpy as np

_max = np.maximum
_min = np.minimum


def clip(x, lo, hi):
    """``min(max(x, lo), hi)`` elementwise (same result as ``np.clip``)."""
    return _min(_max(x, lo), hi)
