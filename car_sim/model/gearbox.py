"""Gearbox: ratios, neutral during a shift, manual and automatic (thesis WF6).

Thesis: ``TotalGearRatio = GearRatio[Gear] * MainGear`` (eq. (17)); a shift
puts the box in neutral for ``GearChangeTime`` and then engages the target.
Here the same, vectorised over vehicles, plus an automatic mode (up/down-shift
rpm, kick-down, a minimum time between shifts against hunting) and a guard
that refuses reverse while rolling forward (and forward gears while rolling
backward) above a speed.

Gear numbers: -1 reverse, 0 neutral, 1..n forward.  ``GEAR_NONE`` in a
request means "no explicit request".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .fastmath import clip

from .schema import param, require

GEAR_NONE = -128


@dataclass(frozen=True, kw_only=True)
class GearboxParams:
    forward_ratios: tuple[float, ...] = param("1", gt=0.0, doc="gear 1..n")
    reverse_ratio: float = param("1", gt=0.0, doc="magnitude; reverse turns the output backwards")
    final_drive: float = param("1", gt=0.0)
    shift_time_s: float = param("s", ge=0.0, doc="time in neutral on every shift")
    efficiency: float = param("1", gt=0.0, le=1.0, default=0.9,
                              doc="gearbox + final drive, applied to driving torque")
    mode: Literal["manual", "automatic"] = param(default="manual")
    upshift_rpm: float = param("rpm", gt=0.0, default=6000.0)
    downshift_rpm: float = param("rpm", gt=0.0, default=2500.0)
    kickdown_throttle: float = param("1", gt=0.0, le=1.0, default=0.9)
    min_time_between_shifts_s: float = param("s", ge=0.0, default=0.8)
    reverse_guard_speed_m_s: float = param("m/s", ge=0.0, default=1.0,
                                           doc="no reverse above this forward speed")

    def __post_init__(self):
        require(len(self.forward_ratios) >= 1, "forward_ratios", list(self.forward_ratios),
                "a non-empty list of gear ratios")
        for i in range(1, len(self.forward_ratios)):
            require(self.forward_ratios[i] < self.forward_ratios[i - 1], f"forward_ratios[{i}]",
                    self.forward_ratios[i],
                    f"a ratio below gear {i}'s {self.forward_ratios[i - 1]:g} (ratios descend)")
        require(self.downshift_rpm < self.upshift_rpm, "downshift_rpm", self.downshift_rpm,
                f"below upshift_rpm ({self.upshift_rpm:g} rpm)")

    def ratio(self, gear: int) -> float:
        """Gearbox ratio of a gear, signed (negative in reverse, 0 in neutral)."""
        if gear == 0:
            return 0.0
        if gear < 0:
            return -self.reverse_ratio
        return self.forward_ratios[gear - 1]


class RatioTable:
    """Signed ratios of many gearboxes, indexed by gear: ``table[v, gear + 1]``."""

    def __init__(self, params: list[GearboxParams]):
        n = max(len(p.forward_ratios) for p in params)
        self.table = np.zeros((len(params), n + 2))
        self.n_forward = np.array([len(p.forward_ratios) for p in params])
        for i, p in enumerate(params):
            self.table[i, 0] = -p.reverse_ratio
            self.table[i, 2:2 + len(p.forward_ratios)] = p.forward_ratios
        self.final_drive = np.array([p.final_drive for p in params])
        self._rows = np.arange(len(params))
        self._total_table = self.table * self.final_drive[:, None]

    def gear_ratio(self, gear):
        """Signed gearbox ratio (without final drive) per vehicle."""
        g = clip(gear, -1, self.n_forward)
        return self.table[self._rows, g + 1]

    def total_ratio(self, gear):
        """Signed total ratio gearbox x final drive (thesis eq. (17))."""
        return self._total_table[self._rows, clip(gear, -1, self.n_forward) + 1]


@dataclass
class GearboxState:
    gear: np.ndarray          # engaged gear (0 while shifting)
    target: np.ndarray        # gear being shifted into (== gear when settled)
    timer_s: np.ndarray       # time left in neutral
    since_shift_s: np.ndarray  # time since the last shift completed (automatic)

    @classmethod
    def initial(cls, n: int, gear: int = 0) -> "GearboxState":
        g = np.full(n, gear, dtype=np.int64)
        return cls(g.copy(), g.copy(), np.zeros(n), np.full(n, 1e9))

    @property
    def shifting(self):
        return self.timer_s > 0.0


@dataclass
class GearboxArrays:
    shift_time_s: np.ndarray
    automatic: np.ndarray
    upshift_rpm: np.ndarray
    downshift_rpm: np.ndarray
    kickdown_throttle: np.ndarray
    min_time_between_shifts_s: np.ndarray
    reverse_guard_speed_m_s: np.ndarray
    n_forward: np.ndarray

    def __post_init__(self):
        self.any_automatic = bool(np.any(self.automatic))

    @classmethod
    def of(cls, params: list[GearboxParams]) -> "GearboxArrays":
        a = lambda name: np.array([getattr(p, name) for p in params], dtype=float)  # noqa: E731
        return cls(a("shift_time_s"), np.array([p.mode == "automatic" for p in params]),
                   a("upshift_rpm"), a("downshift_rpm"), a("kickdown_throttle"),
                   a("min_time_between_shifts_s"), a("reverse_guard_speed_m_s"),
                   np.array([len(p.forward_ratios) for p in params]))


def step_gearbox(state: GearboxState, p: GearboxArrays, ratios: RatioTable,
                 gear_request, shift, throttle, input_rpm_per_gear, speed_m_s, dt):
    """Advance the gearbox state machine by one tick (in place).

    ``gear_request``: explicit target gear or ``GEAR_NONE``; ``shift``: -1, 0,
    +1 edge; ``input_rpm_per_gear(gear)`` returns the input-shaft rpm each
    vehicle would have in ``gear`` at the present wheel speed (used by the
    automatic); ``speed_m_s`` is the forward speed.  Returns the mask of
    requests refused by the reverse guard.
    """
    if (not p.any_automatic and not (state.timer_s > 0.0).any()
            and not shift.any() and (gear_request == GEAR_NONE).all()):
        # Nothing to decide: no shift under way, no request, no automatic.
        # The full path below would only advance the time since the last shift.
        state.since_shift_s = state.since_shift_s + dt
        return np.zeros(len(state.gear), dtype=bool)

    # Finish shifts in progress: the target engages once the neutral time has
    # elapsed (to the nearest tick, so neutral lasts round(shift_time / dt)).
    shifting = state.timer_s > 0.0
    state.timer_s = np.where(shifting, state.timer_s - dt, state.timer_s)
    done = shifting & (state.timer_s <= 0.5 * dt)
    state.gear = np.where(done, state.target, state.gear)
    state.timer_s = np.where(done, 0.0, state.timer_s)
    state.since_shift_s = np.where(done, 0.0, state.since_shift_s + dt)
    busy = state.timer_s > 0.0

    current = state.gear
    want = np.full_like(current, GEAR_NONE)
    explicit = gear_request != GEAR_NONE
    manual = ~p.automatic
    # Manual: explicit gear, or up/down from the gear engaged or being engaged.
    seq = clip(state.target + np.sign(shift), -1, p.n_forward)
    want = np.where(manual & explicit, gear_request, want)
    want = np.where(manual & ~explicit & (shift != 0), seq, want)

    # Automatic: the request selects R / N / D (any forward gear = D).
    auto = p.automatic
    if p.any_automatic:  # (its choice applies to automatic gearboxes only)
        sel = np.where(explicit, np.sign(gear_request), np.sign(current))
        in_drive = auto & (sel > 0)
        rpm_now = input_rpm_per_gear(current)
        rpm_up = input_rpm_per_gear(np.minimum(current + 1, p.n_forward))
        rpm_down = input_rpm_per_gear(np.maximum(current - 1, 1))
        settled = state.since_shift_s >= p.min_time_between_shifts_s
        can_up = in_drive & (current >= 1) & (current < p.n_forward) & settled
        can_down = in_drive & (current > 1) & settled
        up = can_up & (rpm_now > p.upshift_rpm) & (rpm_up > p.downshift_rpm)
        kick = can_down & (throttle >= p.kickdown_throttle) & (rpm_down < 0.92 * p.upshift_rpm)
        down = can_down & ((rpm_now < p.downshift_rpm) | kick) & ~up
        auto_want = np.where(up, current + 1, np.where(down, current - 1, GEAR_NONE))
        auto_want = np.where(in_drive & (current <= 0), 1, auto_want)
        auto_want = np.where(auto & explicit & (sel <= 0) & (gear_request != current),
                             gear_request.clip(-1, 0), auto_want)
        want = np.where(auto, auto_want, want)

    want = np.where(want == GEAR_NONE, GEAR_NONE, clip(want, -1, p.n_forward))
    requested = (want != GEAR_NONE) & (want != current) & (want != state.target)
    guard = p.reverse_guard_speed_m_s
    refused = requested & (((want < 0) & (speed_m_s > guard)) | ((want > 0) & (speed_m_s < -guard)))
    go = requested & ~refused & ~(busy & auto)
    instant = go & (p.shift_time_s <= 0.0)
    delayed = go & ~instant
    state.target = np.where(go, want, state.target)
    state.gear = np.where(instant, want, np.where(delayed, 0, state.gear))
    state.timer_s = np.where(delayed, p.shift_time_s, state.timer_s)
    state.since_shift_s = np.where(instant, 0.0, state.since_shift_s)
    return refused
