"""Engine: torque curve, throttle filter, idle control, rev limiter, engine
braking, optional stall (thesis WF5).

Thesis: ``torque = lerp(curve(rpm)) * throttle``, ``alpha = T / I`` (eq.
(16)), rpm clamped between idle and max.  Here the net torque at throttle
``a`` is ``a T_full(rpm) - (1 - a) T_fric(rpm)``: the full-load curve at
``a = 1`` and pure friction (engine braking) at a closed throttle, with
friction rising linearly with speed.  An idle controller opens the throttle
just enough (feed-forward on friction plus proportional feedback) to hold
idle; a fuel cut with hysteresis limits revs.

All functions are vectorised over vehicles: arrays of shape (V,).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fastmath import clip

from .schema import param, require

RPM_TO_RAD_S = 2.0 * np.pi / 60.0  # [rad/s per rpm]


@dataclass(frozen=True, kw_only=True)
class EngineParams:
    torque_curve: tuple[tuple[float, float], ...] = param(
        "(rpm, N*m)", ge=0.0, doc="full-load torque curve points, rpm strictly increasing")
    idle_rpm: float = param("rpm", gt=0.0)
    rev_limit_rpm: float = param("rpm", gt=0.0, doc="fuel cut above this")
    inertia_kg_m2: float = param("kg*m^2", gt=0.0, doc="crank + flywheel + clutch")
    friction_torque_nm: float = param("N*m", ge=0.0, doc="closed-throttle drag at 0 rpm")
    friction_torque_at_limit_nm: float = param("N*m", ge=0.0,
                                               doc="closed-throttle drag at the rev limit")
    rev_limit_hysteresis_rpm: float = param("rpm", gt=0.0, default=150.0)
    throttle_rise_rate_1_s: float = param("1/s", gt=0.0, default=8.0)
    throttle_fall_rate_1_s: float = param("1/s", gt=0.0, default=12.0)
    idle_gain: float = param("1", ge=0.0, default=5.0,
                             doc="idle throttle per relative rpm error")
    stall_enabled: bool = param(default=False)
    stall_rpm: float = param("rpm", ge=0.0, default=400.0)
    cylinders: int = param("1", ge=1, le=16, default=4,
                           doc="cylinder count of a four-stroke engine: firing frequency "
                           "rpm/60 x cylinders/2 of the synthesised sound (car-sim sound); "
                           "the dynamics do not use it")

    def __post_init__(self):
        curve = self.torque_curve
        require(len(curve) >= 2, "torque_curve", curve, "at least 2 (rpm, N*m) points")
        rpms = [p[0] for p in curve]
        for i in range(1, len(rpms)):
            require(rpms[i] > rpms[i - 1], f"torque_curve[{i}]", list(curve[i]),
                    f"rpm greater than the previous point's {rpms[i - 1]:g} rpm "
                    "(curve sorted by rpm)")
        require(self.idle_rpm < self.rev_limit_rpm, "idle_rpm", self.idle_rpm,
                f"below rev_limit_rpm ({self.rev_limit_rpm:g} rpm)")
        require(rpms[0] <= self.idle_rpm, "torque_curve[0]", list(curve[0]),
                f"a first point at or below idle_rpm ({self.idle_rpm:g} rpm)")
        require(rpms[-1] >= self.rev_limit_rpm, f"torque_curve[{len(curve) - 1}]",
                list(curve[-1]), f"a last point at or above rev_limit_rpm "
                f"({self.rev_limit_rpm:g} rpm)")
        require(self.stall_rpm < self.idle_rpm, "stall_rpm", self.stall_rpm,
                f"below idle_rpm ({self.idle_rpm:g} rpm)")


class TorqueCurves:
    """Piecewise-linear torque curves of many engines, looked up in one call.

    Curves are padded to a common length and offset by row so a single
    ``searchsorted`` serves every vehicle exactly (no resampling).
    """

    def __init__(self, curves):
        n = max(len(c) for c in curves)
        rpm = np.zeros((len(curves), n))
        nm = np.zeros((len(curves), n))
        for i, c in enumerate(curves):
            r = np.array([p[0] for p in c], dtype=float)
            t = np.array([p[1] for p in c], dtype=float)
            pad = n - len(c)
            # Padding repeats the last point just beyond it: constant extension.
            rpm[i] = np.concatenate([r, r[-1] + 1.0 + np.arange(pad)])
            nm[i] = np.concatenate([t, np.full(pad, t[-1])])
        self.rpm = rpm
        self.nm = nm
        self._span = float(rpm.max() - rpm.min() + n + 10.0)
        self._offset = np.arange(len(curves))[:, None] * self._span
        self._flat_rpm = (rpm + self._offset).ravel()
        self._flat_nm = nm.ravel()
        self._raw_rpm = rpm.ravel()
        self._n = n
        self._lo, self._hi = rpm[:, 0].copy(), rpm[:, -1].copy()
        self._row_offset = self._offset[:, 0].copy()
        self._row_start = np.arange(len(curves)) * n
        self._row_last = self._row_start + n - 2   # last segment of each row

    def __call__(self, rpm_values):
        """Torque [N*m] of each engine at its rpm (clamped to the curve ends)."""
        x = clip(rpm_values, self._lo, self._hi)
        j = np.searchsorted(self._flat_rpm, x + self._row_offset, side="right") - 1
        j = clip(j, self._row_start, self._row_last)
        # The offset keys only locate the segment; rounding in ``x + offset``
        # can put x one segment off next to a point, so check against the
        # unshifted points, and interpolate on those: the result then does
        # not depend on which other engines share the table.
        raw = self._raw_rpm
        j = clip(np.where(x < raw[j], j - 1, j), self._row_start, self._row_last)
        j = clip(np.where(x >= raw[j + 1], j + 1, j), self._row_start, self._row_last)
        x0, x1 = raw[j], raw[j + 1]
        y0, y1 = self._flat_nm[j], self._flat_nm[j + 1]
        return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def friction_torque(rpm, friction_nm, friction_at_limit_nm, rev_limit_rpm):
    """Closed-throttle drag [N*m], linear in rpm through the two given points."""
    return friction_nm + (friction_at_limit_nm - friction_nm) * np.maximum(rpm, 0.0) / rev_limit_rpm


def net_torque(full_load_nm, friction_nm, throttle):
    """``a T_full - (1 - a) T_fric`` [N*m]."""
    return throttle * full_load_nm - (1.0 - throttle) * friction_nm


def rate_limit(value, target, rise_per_s, fall_per_s, dt):
    """Move ``value`` towards ``target`` at most ``rise``/``fall`` per second."""
    step = clip(target - value, -fall_per_s * dt, rise_per_s * dt)
    return value + step


def idle_throttle(rpm, idle_rpm, full_load_nm, friction_nm, gain):
    """Throttle the idle controller asks for (0 when rpm is above idle).

    Feed-forward ``T_fric / (T_full + T_fric)`` balances friction at idle, the
    proportional term ``gain (idle - rpm) / idle`` corrects the error.
    """
    ff = friction_nm / np.maximum(full_load_nm + friction_nm, 1e-9)
    fb = gain * (idle_rpm - rpm) / idle_rpm
    return np.where(rpm < idle_rpm, clip(ff + fb, 0.0, 1.0), 0.0)


def rev_limiter(rpm, cut, rev_limit_rpm, hysteresis_rpm):
    """Fuel-cut state: on at the limit, off again ``hysteresis`` below it."""
    return np.where(cut, rpm > rev_limit_rpm - hysteresis_rpm, rpm >= rev_limit_rpm)


def free_rev_step(omega_rad_s, torque_nm, inertia_kg_m2, dt):
    """Engine spinning free (no load): ``omega += T / I dt`` (thesis eq. (16))."""
    return np.maximum(omega_rad_s + torque_nm / inertia_kg_m2 * dt, 0.0)


def peak_figures(params: EngineParams):
    """(peak power W, rpm at it, peak torque N*m, rpm at it) up to the rev limit.

    Exact for the polyline: peak torque is at a point; power ``T(n) * omega``
    is quadratic within a segment, so its maximum is at an end or at the
    segment's stationary point ``n* = (s n0 - t0) / (2 s)``.
    """
    limit = params.rev_limit_rpm
    pts = [(r, t) for r, t in params.torque_curve if r <= limit]
    peak_t_rpm, peak_t = max(pts, key=lambda p: p[1])
    candidates = [r for r, _ in pts] + [limit]
    curve = params.torque_curve
    for (n0, t0), (n1, t1) in zip(curve[:-1], curve[1:]):
        slope = (t1 - t0) / (n1 - n0)
        if slope < 0.0:
            n_star = (slope * n0 - t0) / (2.0 * slope)
            if n0 < n_star < min(n1, limit):
                candidates.append(n_star)
    rpm_pts = [p[0] for p in curve]
    nm_pts = [p[1] for p in curve]
    power = [(float(np.interp(n, rpm_pts, nm_pts)) * n * RPM_TO_RAD_S, n) for n in candidates]
    best_p, best_rpm = max(power)
    return float(best_p), float(best_rpm), float(peak_t), float(peak_t_rpm)
