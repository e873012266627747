"""Engine + clutch + gearbox as one unit, coupled to the driveline.

The thesis let the engine spin free of the wheels.  Here the clutch couples
them, in a way that stays stable when the engine and the wheels live in
different nodes and see each other one tick late (SPEC §1):

* **locked** clutch: engine speed follows the driveline
  (``omega_e = omega_driveshaft * total_ratio``) and the engine inertia is
  reflected to the driveline (``I_e * ratio^2``), so the stiff engine-wheel
  connection is never integrated across the delay;
* **slipping** clutch (launch, below idle, while shifting): a Coulomb
  friction torque ``capacity * sign(slip)`` -- bounded, hence stable -- acts
  between engine and gearbox input; the clutch locks when the slip would
  change sign within a tick and the capacity can carry the engine torque.

Engagement is ``1 - clutch pedal``; with ``auto`` (default) an automatic
launch clutch also limits it by engine speed, so a driver without a clutch
pedal can pull away and the engine does not stall when the car stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fastmath import clip

from . import engine as eng
from .engine import RPM_TO_RAD_S, EngineParams, TorqueCurves
from .gearbox import GearboxArrays, GearboxParams, GearboxState, RatioTable, step_gearbox
from .schema import param, require


@dataclass(frozen=True, kw_only=True)
class ClutchParams:
    max_torque_nm: float = param("N*m", gt=0.0, doc="torque capacity when fully engaged")
    auto: bool = param(default=True, doc="automatic launch clutch driven by engine speed")
    engage_start_rpm: float = param("rpm", gt=0.0, default=1000.0)
    engage_full_rpm: float = param("rpm", gt=0.0, default=2200.0)

    def __post_init__(self):
        require(self.engage_start_rpm < self.engage_full_rpm, "engage_start_rpm",
                self.engage_start_rpm, f"below engage_full_rpm ({self.engage_full_rpm:g} rpm)")


@dataclass
class PowertrainState:
    omega_e_rad_s: np.ndarray
    throttle: np.ndarray      # filtered throttle [0, 1]
    locked: np.ndarray        # clutch locked
    fuel_cut: np.ndarray      # rev limiter active
    stalled: np.ndarray
    gearbox: GearboxState
    slip_rad_s: np.ndarray    # clutch slip (engine - input shaft) of the last tick

    @classmethod
    def initial(cls, idle_rpm: np.ndarray, gear: int = 0) -> "PowertrainState":
        n = len(idle_rpm)
        return cls(idle_rpm * RPM_TO_RAD_S, np.zeros(n), np.zeros(n, bool),
                   np.zeros(n, bool), np.zeros(n, bool), GearboxState.initial(n, gear),
                   np.zeros(n))

    @property
    def rpm(self):
        return self.omega_e_rad_s / RPM_TO_RAD_S


@dataclass
class PowertrainOutput:
    output_torque_nm: np.ndarray     # at the gearbox output (after final drive), signed
    reflected_inertia_kg_m2: np.ndarray  # engine inertia seen at the driveshaft
    engine_torque_nm: np.ndarray     # net engine torque at the crank
    clutch_torque_nm: np.ndarray     # torque through the clutch
    total_ratio: np.ndarray          # signed, 0 in neutral
    engagement: np.ndarray
    refused_shift: np.ndarray


class Powertrain:
    """Constants of many vehicles' engines, clutches and gearboxes."""

    def __init__(self, engines: list[EngineParams], clutches: list[ClutchParams],
                 gearboxes: list[GearboxParams]):
        arr = lambda seq, name: np.array([getattr(x, name) for x in seq], dtype=float)  # noqa
        self.curves = TorqueCurves([e.torque_curve for e in engines])
        self.idle_rpm = arr(engines, "idle_rpm")
        self.rev_limit_rpm = arr(engines, "rev_limit_rpm")
        self.hysteresis_rpm = arr(engines, "rev_limit_hysteresis_rpm")
        self.inertia = arr(engines, "inertia_kg_m2")
        self.friction_nm = arr(engines, "friction_torque_nm")
        self.friction_limit_nm = arr(engines, "friction_torque_at_limit_nm")
        self.rise = arr(engines, "throttle_rise_rate_1_s")
        self.fall = arr(engines, "throttle_fall_rate_1_s")
        self.idle_gain = arr(engines, "idle_gain")
        self.stall_enabled = np.array([e.stall_enabled for e in engines])
        self.stall_rpm = arr(engines, "stall_rpm")
        self.any_stall = bool(np.any(self.stall_enabled))
        self.stall_rad_s = self.stall_rpm * RPM_TO_RAD_S
        self.clutch_max = arr(clutches, "max_torque_nm")
        self.clutch_auto = np.array([c.auto for c in clutches])
        self.engage_start = arr(clutches, "engage_start_rpm")
        self.engage_full = arr(clutches, "engage_full_rpm")
        self.engage_span = self.engage_full - self.engage_start
        self.ratios = RatioTable(gearboxes)
        self.gearbox = GearboxArrays.of(gearboxes)
        self.efficiency = arr(gearboxes, "efficiency")

    def initial_state(self, gear: int = 0) -> PowertrainState:
        return PowertrainState.initial(self.idle_rpm, gear)

    def step(self, s: PowertrainState, throttle_pedal, clutch_pedal, gear_request, shift,
             driveshaft_omega_rad_s, speed_m_s, dt, throttle_scale=1.0) -> PowertrainOutput:
        """One tick.  ``driveshaft_omega_rad_s`` is the (one tick old) speed of
        the gearbox output shaft before the final drive's division, i.e. the
        weighted mean wheel speed; ``throttle_scale`` is traction control's cut.
        """
        ratios = self.ratios

        def input_rpm(gear):
            return np.abs(driveshaft_omega_rad_s * ratios.total_ratio(gear)) / RPM_TO_RAD_S

        refused = step_gearbox(s.gearbox, self.gearbox, ratios, gear_request, shift,
                               s.throttle, input_rpm, speed_m_s, dt)
        total = ratios.total_ratio(s.gearbox.gear)
        in_gear = total != 0.0
        omega_in = driveshaft_omega_rad_s * total  # gearbox input shaft [rad/s]

        # Throttle: pedal filter, traction-control cut, idle control, fuel cut.
        s.throttle = eng.rate_limit(s.throttle, clip(throttle_pedal, 0.0, 1.0) * throttle_scale,
                                    self.rise, self.fall, dt)
        rpm = s.omega_e_rad_s / RPM_TO_RAD_S
        full = self.curves(rpm)
        fric = eng.friction_torque(rpm, self.friction_nm, self.friction_limit_nm,
                                   self.rev_limit_rpm)
        a = np.maximum(s.throttle, eng.idle_throttle(rpm, self.idle_rpm, full, fric,
                                                     self.idle_gain))
        s.fuel_cut = eng.rev_limiter(rpm, s.fuel_cut, self.rev_limit_rpm, self.hysteresis_rpm)
        a = np.where(s.fuel_cut | s.stalled, 0.0, a)
        t_engine = eng.net_torque(full, fric, a)

        # Clutch engagement and capacity.
        engage = 1.0 - clip(clutch_pedal, 0.0, 1.0)
        x = clip((rpm - self.engage_start) / self.engage_span, 0.0, 1.0)
        auto_engage = x * x * (3.0 - 2.0 * x)
        # An automatic clutch stays shut once locked while the input shaft
        # turns above the engagement start (no slip at cruise).
        in_rpm = np.abs(omega_in) / RPM_TO_RAD_S
        hold = s.locked & (in_rpm >= self.engage_start)
        auto_engage = np.where(hold, 1.0, auto_engage)
        engage = np.where(self.clutch_auto, np.minimum(engage, auto_engage), engage)
        engage = np.where(in_gear, engage, 0.0)
        capacity = engage * self.clutch_max

        # Locked: stays locked while the capacity carries the engine torque.
        carries = capacity >= np.abs(t_engine)
        has_capacity = capacity > 0.0
        locked = s.locked & in_gear & carries & has_capacity
        # Stall (optional): a locked engine dragged below stall speed dies.
        if self.any_stall:
            dies = self.stall_enabled & locked & (np.abs(omega_in) < self.stall_rad_s)
            s.stalled = s.stalled | dies
            locked = locked & ~dies

        slip = s.omega_e_rad_s - omega_in
        if locked.all():
            # Every clutch locked (cruising): no slipping torque and nothing
            # left to lock -- what the general case below comes to then.
            t_clutch = t_engine.copy()
            omega_e = omega_in
        else:
            # Slipping: friction torque from engine to input shaft, at most the
            # capacity; proportional to the slip within the band the capacity
            # could close on the engine alone in two ticks, so it fades out
            # instead of chattering around zero slip.
            band = 2.0 * dt * capacity / self.inertia
            t_slip = capacity * clip(slip / np.maximum(band, 1e-9), -1.0, 1.0)
            t_clutch = np.where(locked, t_engine, t_slip)
            omega_free = s.omega_e_rad_s + dt * (t_engine - t_clutch) / self.inertia
            # Lock when the slip closes -- crossed since the last tick (the
            # driveline caught up; it answers one tick late), would cross within
            # this tick (the engine caught up), or lies within the proportional
            # band (where the torque needed is below the capacity) -- and the
            # capacity carries the engine torque.
            crossed = slip * s.slip_rad_s < 0.0
            closes = ~locked & in_gear & has_capacity & (
                crossed | (np.sign(omega_free - omega_in) != np.sign(slip))
                | (np.abs(slip) < band))
            newly = closes & carries
            omega_e = omega_free
            locked = locked | newly
            t_clutch = np.where(newly, t_engine, t_clutch)
            omega_e = np.where(locked, omega_in, omega_e)
            if s.stalled.any():
                omega_e = np.where(s.stalled & ~locked, np.maximum(omega_e, 0.0), omega_e)
        s.omega_e_rad_s = np.maximum(omega_e, 0.0)
        s.locked = locked
        s.slip_rad_s = np.where(in_gear, slip, 0.0)

        eff = np.where(t_clutch * total * driveshaft_omega_rad_s >= 0.0, self.efficiency, 1.0)
        out = t_clutch * total * eff
        reflected = np.where(locked, self.inertia * total * total, 0.0)
        return PowertrainOutput(out, reflected, t_engine, t_clutch, total, engage, refused)
