"""Deterministic ground roughness: seeded value noise over (x, y).

The ray length of a wheel on a rough surface is perturbed by
``roughness_m * noise(x, y)`` with ``noise`` in [-1, 1], bilinear between
lattice points every ``WAVELENGTH_M``; the lattice values come from an
integer hash of (i, j, seed), so the same place gives the same bump in every
run and every process.  Pure numpy.
"""

from __future__ import annotations

import numpy as np

WAVELENGTH_M = 0.6  # [m] lattice spacing of the bumps

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xBF58476D1CE4E5B9)
_M3 = np.uint64(0x94D049BB133111EB)


def _hash01(i, j, seed):
    """Uniform [0, 1) from integer lattice coordinates (splitmix64 mixing)."""
    with np.errstate(over="ignore"):
        z = (i.astype(np.int64).astype(np.uint64) * _M1
             ^ j.astype(np.int64).astype(np.uint64) * _M2
             ^ np.uint64(seed) * _M3)
        z = (z ^ (z >> np.uint64(30))) * _M2
        z = (z ^ (z >> np.uint64(27))) * _M3
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def noise(x_m, y_m, seed: int):
    """Value noise in [-1, 1] at world positions (arrays)."""
    u = np.asarray(x_m) / WAVELENGTH_M
    v = np.asarray(y_m) / WAVELENGTH_M
    i0, j0 = np.floor(u), np.floor(v)
    fu, fv = u - i0, v - j0
    fu = fu * fu * (3 - 2 * fu)
    fv = fv * fv * (3 - 2 * fv)
    i0 = i0.astype(np.int64)
    j0 = j0.astype(np.int64)
    h00 = _hash01(i0, j0, seed)
    h10 = _hash01(i0 + 1, j0, seed)
    h01 = _hash01(i0, j0 + 1, seed)
    h11 = _hash01(i0 + 1, j0 + 1, seed)
    top = h00 + (h10 - h00) * fu
    bottom = h01 + (h11 - h01) * fu
    return 2.0 * (top + (bottom - top) * fv) - 1.0
