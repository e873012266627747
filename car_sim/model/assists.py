"""Traction control (ABS lives in :mod:`car_sim.model.brakes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fastmath import clip

from .schema import param


@dataclass(frozen=True, kw_only=True)
class TractionControlParams:
    enabled: bool = param(default=False)
    slip_threshold: float = param("1", gt=0.0, lt=2.0, default=0.15)
    cut_rate_1_s: float = param("1/s", gt=0.0, default=8.0)
    restore_rate_1_s: float = param("1/s", gt=0.0, default=3.0)
    min_scale: float = param("1", ge=0.0, le=1.0, default=0.1)


def traction_control_step(scale, max_driven_slip, enabled, threshold, cut_rate, restore_rate,
                          min_scale, dt):
    """Throttle scale per vehicle: cut while a driven wheel spins past the
    threshold, restored otherwise."""
    spinning = enabled & (max_driven_slip > threshold)
    new = np.where(spinning, scale - cut_rate * dt, scale + restore_rate * dt)
    return np.where(enabled, clip(new, min_scale, 1.0), 1.0)
