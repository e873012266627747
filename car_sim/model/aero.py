"""Aerodynamic drag and downforce (not in the thesis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .schema import param


@dataclass(frozen=True, kw_only=True)
class AeroParams:
    drag_area_m2: float = param("m^2", ge=0.0, doc="Cd * A")
    downforce_area_m2: float = param("m^2", ge=0.0, default=0.0, doc="Cl * A (downforce > 0)")
    downforce_front_share: float = param("1", ge=0.0, le=1.0, default=0.5)
    air_density_kg_m3: float = param("kg/m^3", gt=0.0, default=1.225, doc="ISA sea level")


def drag_force(velocity_m_s, speed_m_s, half_rho_cda):
    """Drag ``-1/2 rho CdA |v| v`` [N] for velocities of shape (V, 3), given
    their speeds and ``1/2 rho CdA`` [kg/m] per vehicle."""
    return -(half_rho_cda * speed_m_s)[:, None] * velocity_m_s


def downforce(speed_m_s, downforce_area_m2, air_density_kg_m3):
    """Downforce ``1/2 rho ClA v^2`` [N] (positive pushes down)."""
    return 0.5 * air_density_kg_m3 * downforce_area_m2 * speed_m_s ** 2
