"""Transmission: torque split over axles and wheels, differentials (thesis WF7).

Thesis eq. (18): ``T_wheel = T_engine * TotalGearRatio * TorqueRatio * 0.5``
-- the axle share, halved by the differential.  Here the gearbox output
torque is split over any number of driven axles by their shares (the centre
differential's fixed split) and equally between an axle's wheels (an open
differential's defining property).  Locked and limited-slip differentials act
as speed couplings in the wheel integration (:mod:`car_sim.model.wheel`);
their capacity comes from :func:`lsd_capacity`.

Kinematics consistent with that split (power balance of an open
differential): the driveshaft turns at the share-weighted mean wheel speed,
``omega_ds = sum_i w_i omega_i`` with ``w_i = share_axle / wheels_on_axle``,
and the engine inertia reflected through a locked clutch is shared the same
way, ``I_i = I_ds * w_i``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .schema import param

DiffType = Literal["open", "locked", "limited_slip"]


@dataclass(frozen=True, kw_only=True)
class DifferentialParams:
    type: DiffType = param(default="open")
    preload_nm: float = param("N*m", ge=0.0, default=0.0, doc="limited-slip breakaway torque")
    lock_ratio: float = param("1", ge=0.0, le=1.0, default=0.0,
                              doc="limited-slip: extra capacity per N*m of input torque")


def wheel_torques(output_torque_nm, vehicle_of_wheel, weight):
    """Drive torque per wheel: ``T_out * share_axle / wheels_on_axle`` [N*m]."""
    return output_torque_nm[vehicle_of_wheel] * weight


def driveshaft_speed(omega_rad_s, vehicle_of_wheel, weight, n_vehicles):
    """Share-weighted mean wheel speed per vehicle [rad/s]."""
    return np.bincount(vehicle_of_wheel, weights=omega_rad_s * weight, minlength=n_vehicles)


def reflected_inertia(driveshaft_inertia_kg_m2, vehicle_of_wheel, weight):
    """Driveline inertia seen by each wheel: ``I_ds * w_i`` [kg*m^2]."""
    return driveshaft_inertia_kg_m2[vehicle_of_wheel] * weight


def lsd_capacity(diff_type, preload_nm, lock_ratio, input_torque_nm):
    """Torque a differential may transfer between its sides [N*m].

    0 for open, infinite for locked, ``preload + lock_ratio |T_in|`` for a
    limited-slip differential (a clutch-pack LSD's torque bias).
    """
    lsd = preload_nm + lock_ratio * np.abs(input_torque_nm)
    return np.where(diff_type == 2, np.inf, np.where(diff_type == 1, lsd, 0.0))


DIFF_CODE = {"open": 0, "limited_slip": 1, "locked": 2}
