"""Many vehicles' model in arrays: the per-tick pipeline every runner uses.

The tick is split the way the ROS node graph splits it (SPEC §3), so the
offline runner and the nodes call the same code:

1. :meth:`VehicleSet.step_controls` -- input mapping: pedal filters,
   speed-limited, rate-limited steering, per-wheel Ackermann angles;
2. :meth:`VehicleSet.step_powertrain` -- engine + clutch + gearbox against the
   (one tick old) driveshaft speed;
3. :meth:`VehicleSet.wheel_torques` -- transmission and brakes: drive and
   brake torque per wheel, reflected inertia, ABS;
4. :meth:`VehicleSet.step_wheels` -- tire forces and wheel spin from contact
   velocities and loads (the world supplies those from its rays).

Arrays are shape (V,) per vehicle and (W,) per wheel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .fastmath import clip

from . import brakes as brk
from . import drivetrain as dt_model
from . import steering as steer_model
from .assists import traction_control_step
from .gearbox import GEAR_NONE
from .powertrain import Powertrain, PowertrainOutput, PowertrainState
from .surface import SurfaceTable
from .vehicle import VehicleParams, WheelLayout
from .wheel import Coupling, TireWheelArrays, TireWheelResult, TireWheelState, step_tire_wheel


@dataclass
class DriverInputs:
    """Raw inputs per vehicle (arrays of shape (V,))."""

    throttle: np.ndarray
    brake: np.ndarray
    clutch: np.ndarray
    handbrake: np.ndarray
    steer: np.ndarray
    gear_request: np.ndarray
    shift: np.ndarray

    @classmethod
    def neutral(cls, n: int, brake: float = 0.0) -> "DriverInputs":
        z = np.zeros(n)
        return cls(z.copy(), np.full(n, brake), z.copy(), z.copy(), z.copy(),
                   np.full(n, GEAR_NONE, dtype=np.int64), np.zeros(n, dtype=np.int64))


@dataclass
class Controls:
    """Filtered controls of one tick."""

    throttle: np.ndarray      # pedal as requested [0, 1] (the engine filters it)
    brake: np.ndarray         # filtered pedal [0, 1]
    clutch: np.ndarray
    handbrake: np.ndarray
    steer_angle_rad: np.ndarray   # reference road-wheel angle per vehicle
    wheel_angle_rad: np.ndarray   # per wheel, Ackermann
    gear_request: np.ndarray
    shift: np.ndarray


@dataclass
class VehicleSetState:
    powertrain: PowertrainState
    wheels: TireWheelState
    brake_pedal: np.ndarray
    steer_angle_rad: np.ndarray
    abs_factor: np.ndarray
    tcs_scale: np.ndarray
    driveshaft_omega_rad_s: np.ndarray
    extra: dict = field(default_factory=dict)


class VehicleSet:
    """Constants of ``len(vehicles)`` vehicles laid out as arrays."""

    def __init__(self, vehicles: list[VehicleParams], surfaces: SurfaceTable):
        self.vehicles = list(vehicles)
        self.surfaces = surfaces
        self.n = len(self.vehicles)
        L = self.layout = WheelLayout.of(self.vehicles)
        self.n_wheels = len(L.vehicle)
        self.powertrain = Powertrain([v.engine for v in vehicles], [v.clutch for v in vehicles],
                                     [v.gearbox for v in vehicles])

        def per_wheel(get):
            return np.array([get(self.vehicles[v].axles[a])
                             for v, a in zip(L.vehicle, L.axle)], dtype=float)

        self.tire = TireWheelArrays(
            radius_m=L.radius_m, inertia_kg_m2=L.inertia_kg_m2,
            nominal_load_n=per_wheel(lambda a: a.tire.nominal_load_n),
            load_sensitivity=per_wheel(lambda a: a.tire.load_sensitivity),
            grip_scale=per_wheel(lambda a: a.tire.grip_scale),
            sigma_long_m=per_wheel(lambda a: a.tire.relaxation_length_long_m),
            sigma_lat_m=per_wheel(lambda a: a.tire.relaxation_length_lat_m),
            low_speed_m_s=per_wheel(lambda a: a.tire.low_speed_m_s),
            low_speed_damping_ratio=per_wheel(lambda a: a.tire.low_speed_damping_ratio),
            rolling_resistance_scale=per_wheel(lambda a: a.tire.rolling_resistance_scale),
        )
        arr = lambda get: np.array([get(v) for v in self.vehicles], dtype=float)  # noqa: E731
        self.brake_max_nm = arr(lambda v: v.brakes.max_torque_nm)
        self.handbrake_nm = arr(lambda v: v.brakes.handbrake_torque_nm)
        self.brake_rise = arr(lambda v: v.brakes.pedal_rise_rate_1_s)
        self.brake_fall = arr(lambda v: v.brakes.pedal_fall_rate_1_s)
        self.abs_enabled = np.array([v.brakes.abs.enabled for v in self.vehicles])
        self.abs_threshold = arr(lambda v: v.brakes.abs.slip_threshold)
        self.abs_release = arr(lambda v: v.brakes.abs.release_rate_1_s)
        self.abs_apply = arr(lambda v: v.brakes.abs.apply_rate_1_s)
        self.abs_min_speed = arr(lambda v: v.brakes.abs.min_speed_m_s)
        self.tcs_enabled = np.array([v.traction_control.enabled for v in self.vehicles])
        self.tcs = {k: arr(lambda v, k=k: getattr(v.traction_control, k))
                    for k in ("slip_threshold", "cut_rate_1_s", "restore_rate_1_s", "min_scale")}
        st = {k: arr(lambda v, k=k: getattr(v.steering, k))
              for k in ("max_angle_low_speed_rad", "max_angle_high_speed_rad", "low_speed_m_s",
                        "high_speed_m_s", "rate_rad_s", "ackermann")}
        self.steer = st
        self.drag_area_m2 = arr(lambda v: v.aero.drag_area_m2)
        self.downforce_area_m2 = arr(lambda v: v.aero.downforce_area_m2)
        self.downforce_front_share = arr(lambda v: v.aero.downforce_front_share)
        self.air_density = arr(lambda v: v.aero.air_density_kg_m3)
        self._build_couplings()

        # Per-wheel copies of per-vehicle constants (gathered once, not per tick).
        wv = L.vehicle
        self._wheel_abs = {k: getattr(self, "abs_" + k)[wv]
                           for k in ("enabled", "threshold", "release", "apply", "min_speed")}
        self._wheel_brake_max_nm = self.brake_max_nm[wv]
        self._wheel_handbrake_nm = self.handbrake_nm[wv]
        self._wheel_ackermann = st["ackermann"][wv]
        self._any_abs = bool(np.any(self.abs_enabled))
        self._any_tcs = bool(np.any(self.tcs_enabled))
        self._surface_cache = None   # (surface ids, SurfaceArrays) of the last tick

    # ------------------------------------------------------------------
    def _build_couplings(self):
        """Differential couplings: per-axle (left vs right) and centre (axle vs axle)."""
        L = self.layout
        axle_rows, axle_caps = [], []
        centre_rows, centre_caps = [], []
        wheel_index = {}
        for w, (v, a) in enumerate(zip(L.vehicle, L.axle)):
            wheel_index.setdefault((int(v), int(a)), []).append(w)
        for v_index, v in enumerate(self.vehicles):
            for a_index, axle in enumerate(v.axles):
                d = axle.differential
                if d.type != "open":
                    left, right = wheel_index[(v_index, a_index)]
                    k = len(axle_caps)
                    axle_rows += [(left, k, 0), (right, k, 1)]
                    axle_caps.append((v_index, a_index, d))
            driven = v.driven_axles
            c = v.drivetrain.centre_differential
            if len(driven) >= 2 and c.type != "open":
                for a0, a1 in zip(driven[:-1], driven[1:]):
                    k = len(centre_caps)
                    centre_rows += [(w, k, 0) for w in wheel_index[(v_index, a0)]]
                    centre_rows += [(w, k, 1) for w in wheel_index[(v_index, a1)]]
                    centre_caps.append((v_index, a0, c))

        def make(rows):
            if not rows:
                return Coupling(np.zeros(0, np.int64), np.zeros(0, np.int64),
                                np.zeros(0, np.int64), 0)
            r = np.array(rows, dtype=np.int64)
            return Coupling(r[:, 0], r[:, 1], r[:, 2], int(r[:, 1].max()) + 1)

        self._axle_coupling, self._axle_caps = make(axle_rows), axle_caps
        self._centre_coupling, self._centre_caps = make(centre_rows), centre_caps
        self._centre_passes = max([len(v.driven_axles) - 1 for v in self.vehicles] + [1])
        # An axle differential's input is its axle's share of the gearbox
        # output; a centre differential's is the whole output.
        self._axle_diffs = _DiffArrays(axle_caps, [self.vehicles[v].axles[a].drive_share
                                                   for v, a, _ in axle_caps])
        self._centre_diffs = _DiffArrays(centre_caps, None)

    # ------------------------------------------------------------------
    def initial_state(self, gear: int = 0) -> VehicleSetState:
        n = self.n
        return VehicleSetState(
            powertrain=self.powertrain.initial_state(gear),
            wheels=TireWheelState.zeros(self.n_wheels),
            brake_pedal=np.zeros(n), steer_angle_rad=np.zeros(n),
            abs_factor=np.ones(self.n_wheels), tcs_scale=np.ones(n),
            driveshaft_omega_rad_s=np.zeros(n))

    def step_controls(self, s: VehicleSetState, inp: DriverInputs, speed_m_s, dt) -> Controls:
        """Input mapping: clamp, filter brake pedal, steer with limit and rate."""
        st = self.steer
        s.brake_pedal = brk.filter_pedal(s.brake_pedal, inp.brake, self.brake_rise,
                                         self.brake_fall, dt)
        s.steer_angle_rad = steer_model.step_steer_angle(
            s.steer_angle_rad, inp.steer, speed_m_s, st["max_angle_low_speed_rad"],
            st["max_angle_high_speed_rad"], st["low_speed_m_s"], st["high_speed_m_s"],
            st["rate_rad_s"], dt)
        L = self.layout
        axle_angle = s.steer_angle_rad[L.vehicle] * L.steering_mult
        wheel_angle = steer_model.ackermann_angles(axle_angle, L.y_m, L.steer_lever_m,
                                                   self._wheel_ackermann)
        return Controls(clip(inp.throttle, 0.0, 1.0), s.brake_pedal,
                        clip(inp.clutch, 0.0, 1.0), clip(inp.handbrake, 0.0, 1.0),
                        s.steer_angle_rad, wheel_angle, inp.gear_request, inp.shift)

    def step_powertrain(self, s: VehicleSetState, c: Controls, speed_m_s, dt) -> PowertrainOutput:
        return self.powertrain.step(s.powertrain, c.throttle, c.clutch, c.gear_request, c.shift,
                                    s.driveshaft_omega_rad_s, speed_m_s, dt,
                                    throttle_scale=s.tcs_scale)

    def wheel_torques(self, s: VehicleSetState, c: Controls, out: PowertrainOutput,
                      wheel_speed_m_s, dt):
        """(drive torque, brake torque, reflected inertia) per wheel; updates ABS/TCS."""
        L = self.layout
        drive = dt_model.wheel_torques(out.output_torque_nm, L.vehicle, L.drive_weight)
        if self._any_abs:  # without ABS anywhere the factor stays 1 (as abs_step gives)
            ab = self._wheel_abs
            s.abs_factor = brk.abs_step(s.abs_factor, s.wheels.slip_long, wheel_speed_m_s,
                                        ab["enabled"], ab["threshold"], ab["release"],
                                        ab["apply"], ab["min_speed"], dt)
        brake = brk.brake_torques(c.brake[L.vehicle], c.handbrake[L.vehicle],
                                  self._wheel_brake_max_nm, L.brake_weight,
                                  self._wheel_handbrake_nm, L.handbrake, s.abs_factor)
        reflected = dt_model.reflected_inertia(out.reflected_inertia_kg_m2, L.vehicle,
                                               L.drive_weight)
        if self._any_tcs:
            driven_slip = np.where(L.drive_weight > 0, s.wheels.slip_long, -np.inf)
            max_slip = np.full(self.n, -np.inf)
            np.maximum.at(max_slip, L.vehicle, driven_slip)
            s.tcs_scale = traction_control_step(
                s.tcs_scale, max_slip, self.tcs_enabled, self.tcs["slip_threshold"],
                self.tcs["cut_rate_1_s"], self.tcs["restore_rate_1_s"], self.tcs["min_scale"], dt)
        return drive, brake, reflected

    def step_wheels(self, s: VehicleSetState, vx, vy, fz, surface_ids, drive, brake, reflected,
                    output_torque_nm, dt) -> TireWheelResult:
        """Tire forces and wheel spin for one tick; updates the driveshaft speed.

        ``output_torque_nm`` (per vehicle, the gearbox output this tick's drive
        torques were split from) sets the limited-slip differentials' capacity.
        """
        L = self.layout
        out_t = output_torque_nm
        couplings = []
        if self._axle_coupling.n_pairs:
            couplings.append((self._axle_coupling, self._axle_diffs.capacity(out_t)))
        if self._centre_coupling.n_pairs:
            cap = self._centre_diffs.capacity(out_t)
            couplings += [(self._centre_coupling, cap)] * self._centre_passes
        result = step_tire_wheel(s.wheels, vx, vy, fz, drive, brake, self.tire,
                                 self._surface_arrays(surface_ids), dt, couplings, reflected)
        s.driveshaft_omega_rad_s = dt_model.driveshaft_speed(s.wheels.omega_rad_s, L.vehicle,
                                                             L.drive_weight, self.n)
        return result

    def _surface_arrays(self, surface_ids):
        """``SurfaceTable.gather``, reused while every wheel stays on the same
        surface (the usual case: gathering and deriving the curve constants
        every tick would cost more than the comparison)."""
        cached = self._surface_cache
        if (cached is not None and len(cached[0]) == len(surface_ids)
                and (cached[0] == surface_ids).all()):
            return cached[1]
        arrays = self.surfaces.gather(surface_ids)
        self._surface_cache = (np.array(surface_ids, copy=True), arrays)
        return arrays


class _DiffArrays:
    """The constants of a list of locked / limited-slip differentials
    ``(vehicle, axle, DifferentialParams)`` as arrays; the input torque of
    each is its vehicle's gearbox output times ``share`` (1 if None)."""

    def __init__(self, caps, share):
        self.vehicle = np.array([v for v, _, _ in caps], dtype=np.int64)
        self.code = np.array([dt_model.DIFF_CODE[d.type] for _, _, d in caps])
        self.preload_nm = np.array([d.preload_nm for _, _, d in caps], dtype=float)
        self.lock_ratio = np.array([d.lock_ratio for _, _, d in caps], dtype=float)
        self.share = None if share is None else np.array(share, dtype=float)

    def capacity(self, output_torque_nm):
        t_in = output_torque_nm[self.vehicle]
        if self.share is not None:
            t_in = t_in * self.share
        return dt_model.lsd_capacity(self.code, self.preload_nm, self.lock_ratio, t_in)
