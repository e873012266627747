"""Wheel spin with tire reaction, brakes and differential couplings (WF3, WF8).

Thesis eqs. (7)-(12), (19)-(23): ``I = m r^2 / 2``, ``omega += T / I dt``.  A
wheel's spin is stiff against its tire (a small inertia on a stiff slip
curve), so integrating it explicitly needs a tiny step.  This module
integrates wheel spin and the relaxed longitudinal slip together with a
linearly implicit (backward) Euler step: the tire force is linearised about
the current state with its secant slope, which keeps the step stable at any
time step the chassis itself tolerates.

Brake and rolling-resistance torques are Coulomb friction: they oppose the
wheel's would-be motion and at most stop it, so a braked wheel never reverses
and a stopped, braked wheel stays stopped (thesis WF8).

Locked and limited-slip differentials are couplings between groups of wheels
that transfer the torque needed to equalise their mean speeds, up to a
capacity (infinite when locked); solved per step, so they too are stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fastmath import clip

from . import tire as tire_model


def wheel_inertia(mass_kg, radius_m):
    """Solid-disc wheel inertia ``m r^2 / 2`` [kg*m^2] (thesis eq. (7))."""
    return 0.5 * np.asarray(mass_kg) * np.asarray(radius_m) ** 2


@dataclass
class TireWheelState:
    """Per-wheel dynamic state (arrays of shape (W,))."""

    omega_rad_s: np.ndarray
    slip_long: np.ndarray  # relaxed slip ratio [1]
    slip_lat: np.ndarray   # relaxed lateral slip, -tan(alpha) [1]

    @classmethod
    def zeros(cls, n: int) -> "TireWheelState":
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))


@dataclass
class TireWheelArrays:
    """Per-wheel constants for :func:`step_tire_wheel` (arrays of shape (W,))."""

    radius_m: np.ndarray
    inertia_kg_m2: np.ndarray
    nominal_load_n: np.ndarray
    load_sensitivity: np.ndarray
    grip_scale: np.ndarray
    sigma_long_m: np.ndarray
    sigma_lat_m: np.ndarray
    low_speed_m_s: np.ndarray
    low_speed_damping_ratio: np.ndarray
    rolling_resistance_scale: np.ndarray


@dataclass
class SurfaceArrays:
    """Per-wheel surface properties under each contact (arrays of shape (W,))."""

    friction: np.ndarray
    rolling_resistance: np.ndarray
    mf_long: tuple  # (B, C, D, E)
    mf_lat: tuple
    peak_long: np.ndarray
    peak_lat: np.ndarray
    aquaplaning_speed_m_s: np.ndarray
    wading_drag_n_s2_m2: np.ndarray

    def __post_init__(self):
        # Constants of the curves that step_tire_wheel needs every tick.
        B, C, D, _ = self.mf_long
        self.initial_slope_long = tire_model.initial_slope(B, C, D)
        self.slope_step_long = 1e-4 * self.peak_long   # finite-difference step
        self.slope_step_long_neg = -self.slope_step_long
        self.any_wading = bool(np.any(self.wading_drag_n_s2_m2 > 0.0))
        # slip_state_cap = rest + (SLIP_STATE_LIMIT - rest) * t, rest = 1 / (B C)
        self.cap_rest_long = 1.0 / (B * C)
        self.cap_span_long = tire_model.SLIP_STATE_LIMIT - self.cap_rest_long
        B, C, _, _ = self.mf_lat
        self.cap_rest_lat = 1.0 / (B * C)
        self.cap_span_lat = tire_model.SLIP_STATE_LIMIT - self.cap_rest_lat


@dataclass
class TireWheelResult:
    fx_n: np.ndarray            # longitudinal force at the contact, wheel frame [N]
    fy_n: np.ndarray            # lateral force at the contact, wheel frame [N]
    drag_n: np.ndarray          # wading drag along wheel x [N] (already in fx_n)
    rolling_torque_nm: np.ndarray
    mu_long: np.ndarray
    mu_lat: np.ndarray


@dataclass
class Coupling:
    """Differential couplings at one level of the driveline tree.

    Each coupling ``k`` has side A and side B wheel groups.  Membership rows:
    ``wheel[m]`` belongs to coupling ``pair[m]`` on ``side[m]`` (0 = A, 1 = B).
    ``capacity_nm[k]`` bounds the transferred torque (``inf`` = locked).
    """

    wheel: np.ndarray
    pair: np.ndarray
    side: np.ndarray
    n_pairs: int

    def __post_init__(self):
        key = self.pair * 2 + self.side
        self._key = key
        self._count = np.bincount(key, minlength=2 * self.n_pairs).astype(float)
        self._n = self._count[key]
        self._sign = np.where(self.side == 0, -1.0, 1.0)  # side A gives, side B takes


def _surface_mu(p: TireWheelArrays, s: SurfaceArrays, fz, speed):
    mu = tire_model.load_sensitive_mu(s.friction * p.grip_scale, fz,
                                      p.nominal_load_n, p.load_sensitivity)
    ratio = speed / s.aquaplaning_speed_m_s
    return mu / (1.0 + ratio * ratio)


def low_speed_damping_gain(speed_m_s, p: TireWheelArrays, s: SurfaceArrays, mu):
    """``w tau`` of the low-speed damping term (see :mod:`car_sim.model.tire`):
    the damped slip is ``u + w tau v_slip / sigma``.  ``speed_m_s`` is the
    contact's longitudinal speed (its sign does not matter).

    Depends on the contact speed and friction only, so one value serves every
    force evaluation of a tick.
    """
    if (np.abs(speed_m_s) >= p.low_speed_m_s).all():
        # Every wheel above the low-speed band: the weight is exactly 0
        # (0.5 (1 + cos(pi))), and so is w tau -- skip computing tau.
        return np.zeros(np.shape(speed_m_s))
    w = tire_model.low_speed_weight(speed_m_s, p.low_speed_m_s)
    tau = tire_model.low_speed_damping_time(p.low_speed_damping_ratio, p.sigma_long_m,
                                            s.initial_slope_long, mu)
    return w * tau


def step_tire_wheel(state: TireWheelState, vx, vy, fz, drive_torque_nm, brake_torque_nm,
                    p: TireWheelArrays, s: SurfaceArrays, dt: float,
                    couplings: list[tuple[Coupling, np.ndarray]] = (),
                    extra_inertia_kg_m2=0.0) -> TireWheelResult:
    """Advance wheel spin and slip states by ``dt``; return this step's forces.

    ``vx``/``vy`` are the contact-point velocity in the wheel frame [m/s],
    ``fz`` the normal load [N] (0 in the air), ``drive_torque_nm`` the signed
    driveline torque, ``brake_torque_nm`` the brake torque magnitude.
    ``extra_inertia_kg_m2`` is driveline inertia reflected to each wheel.
    ``state`` is updated in place.  Forces are evaluated at the new state so
    the chassis receives what the wheel integration assumed.

    (This is the per-tick hot path: terms shared by several of the formulas
    below are computed once, with the same operations in the same order as
    the formulas they come from.)
    """
    fz = np.maximum(fz, 0.0)
    speed = np.hypot(vx, vy)
    abs_vx = np.abs(vx)
    mu = _surface_mu(p, s, fz, speed)
    r = p.radius_m
    inertia = p.inertia_kg_m2 + extra_inertia_kg_m2
    slip_long, slip_lat = state.slip_long, state.slip_lat
    # Damped slip u_eff = u + d v_slip, v_slip = omega r - vx; d depends on
    # vx and mu only, so it holds for the whole step.
    wt = low_speed_damping_gain(abs_vx, p, s, mu)
    d = wt / p.sigma_long_m
    v_slip = state.omega_rad_s * r - vx
    u_eff0 = slip_long + wt * v_slip / p.sigma_long_m

    # Tangent slope dFx/du_eff by a forward difference, kept within
    # [0, initial slope]: implicit where the curve is stiff (before the
    # peak), explicit where it is flat or falling (sliding), which is not stiff.
    # Fx at u_eff0 and at u_eff0 + h come from one evaluation on both rows.
    slope0 = s.initial_slope_long * mu * fz
    h = np.where(u_eff0 < 0.0, s.slope_step_long_neg, s.slope_step_long)
    fx0, fx_h = tire_model.combined_fx(np.stack((u_eff0, u_eff0 + h)), slip_lat, fz, mu,
                                       s.mf_long, s.peak_long, s.peak_lat)
    k = clip((fx_h - fx0) / h, 0.0, slope0)

    sigma_x = tire_model.relaxation_length(p.sigma_long_m, slip_long, s.peak_long)
    a = dt / sigma_x
    b = 1.0 + a * abs_vx
    g = v_slip - abs_vx * slip_long
    # A state held at its bound cannot move further that way: no slope there.
    # (tire.slip_state_cap, its per-surface constants precomputed.)
    cap_t = clip(speed / p.low_speed_m_s, 0.0, 1.0)
    limit = s.cap_rest_long + s.cap_span_long * cap_t
    pinned = (np.abs(slip_long) >= limit * (1 - 1e-9)) & (g * slip_long > 0)
    a_eff = np.where(pinned, 0.0, a)
    dt_r = dt * r
    k_dt_r = dt_r * r * k
    i_eff = inertia + k_dt_r * (a_eff / b + d)
    d_omega = (dt * (drive_torque_nm - r * fx0) - dt_r * k * a_eff * g / b) / i_eff
    omega_free = state.omega_rad_s + d_omega

    rolling = tire_model.rolling_resistance_force_n(fz, s.rolling_resistance
                                                    * p.rolling_resistance_scale) * r
    capacity = (np.maximum(brake_torque_nm, 0.0) + rolling) * dt / i_eff
    omega = np.sign(omega_free) * np.maximum(np.abs(omega_free) - capacity, 0.0)

    for coupling, capacity_nm in couplings:
        omega = couple(omega, i_eff, coupling, capacity_nm, dt)

    state.omega_rad_s = omega
    v_slip = omega * r - vx
    state.slip_long = clip((slip_long + a * v_slip) / b, -limit, limit)
    sigma_y = tire_model.relaxation_length(p.sigma_lat_m, slip_lat, s.peak_lat)
    state.slip_lat = tire_model.relax_lateral(slip_lat, vy, vx, sigma_y, dt,
                                              s.cap_rest_lat + s.cap_span_lat * cap_t)

    u_eff = state.slip_long + wt * v_slip / p.sigma_long_m
    fx, fy = tire_model.combined_forces(u_eff, state.slip_lat, fz, mu, mu, s.mf_long, s.mf_lat,
                                        s.peak_long, s.peak_lat)
    if s.any_wading:
        drag = -s.wading_drag_n_s2_m2 * vx * abs_vx * (fz > 0)
        fx = fx + drag
    else:  # no standing water under any wheel: the drag is zero
        drag = np.zeros_like(fx)
    return TireWheelResult(fx, fy, drag, rolling, mu, mu)


def couple(omega, inertia, coupling: Coupling, capacity_nm, dt):
    """Transfer torque between the two sides of each coupling to equalise
    their mean speeds, bounded by ``capacity_nm`` per coupling.

    A torque T taken from side A is shared equally by A's wheels (an open
    differential below it) and given to B likewise.  Side mean-speed change
    per unit torque is ``dt * sum(1/I) / n^2``, so the equalising torque is
    ``(W_A - W_B) / (dt (c_A + c_B))``.
    """
    if coupling.n_pairs == 0:
        return omega
    key = coupling._key
    n = coupling._n
    w = coupling.wheel
    inertia_w = inertia[w]
    sums = np.bincount(key, weights=omega[w] / n, minlength=2 * coupling.n_pairs)
    comp = np.bincount(key, weights=1.0 / (inertia_w * n * n), minlength=2 * coupling.n_pairs)
    mean_a, mean_b = sums[0::2], sums[1::2]
    torque = (mean_a - mean_b) / (dt * (comp[0::2] + comp[1::2]))
    torque = clip(torque, -capacity_nm, capacity_nm)
    out = omega.copy()
    out[w] += coupling._sign * torque[coupling.pair] * dt / (n * inertia_w)
    return out
