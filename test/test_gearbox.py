"""Gearbox: neutral for exactly shift_time (thesis WF6), guards, automatic."""

import numpy as np
import pytest

from car_sim.config import load_vehicle
from car_sim.model.engine import RPM_TO_RAD_S
from car_sim.model.gearbox import GEAR_NONE, GearboxArrays, GearboxState, RatioTable, step_gearbox
from car_sim.model.powertrain import Powertrain

SKY = load_vehicle("skyline_2000gtr")


@pytest.mark.parametrize("dt", [0.002, 0.008])
def test_zero_drive_torque_for_exactly_shift_time(dt):
    """Locked in 2nd, shift to 3rd: the output torque is 0 for shift_time."""
    pt = Powertrain([SKY.engine], [SKY.clutch], [SKY.gearbox])
    s = pt.initial_state(gear=2)
    ratio2 = SKY.gearbox.ratio(2) * SKY.gearbox.final_drive
    s.omega_e_rad_s[:] = 4000 * RPM_TO_RAD_S
    s.locked[:] = True
    s.throttle[:] = 1.0  # pedal filter already settled
    shaft = np.array([4000 * RPM_TO_RAD_S / ratio2])
    args = (np.zeros(1), np.full(1, GEAR_NONE))
    torques = []
    for k in range(int(1.0 / dt)):
        shift = np.array([1 if k == 10 else 0])
        out = pt.step(s, np.ones(1), args[0], args[1], shift, shaft, np.array([20.0]), dt)
        torques.append(out.output_torque_nm[0])
    torques = np.array(torques)
    zero = np.nonzero(torques == 0.0)[0]
    assert zero[0] == 10 and np.all(np.diff(zero) == 1)
    assert len(zero) * dt == pytest.approx(SKY.gearbox.shift_time_s, abs=0.5 * dt)
    assert s.gearbox.gear[0] == 3
    assert torques[:10].min() > 0 and torques[zero[-1] + 1] != 0.0


def _box(mode="manual", n=1):
    from dataclasses import replace
    gb = replace(SKY.gearbox, mode=mode)
    return GearboxArrays.of([gb] * n), RatioTable([gb] * n)


def test_no_reverse_while_rolling_forward():
    p, table = _box()
    s = GearboxState.initial(1, gear=2)
    refused = step_gearbox(s, p, table, np.array([-1]), np.array([0]), np.zeros(1),
                           lambda g: np.zeros(1), np.array([5.0]), 0.002)
    assert refused[0] and s.gear[0] == 2 and s.target[0] == 2
    refused = step_gearbox(s, p, table, np.array([-1]), np.array([0]), np.zeros(1),
                           lambda g: np.zeros(1), np.array([0.2]), 0.002)
    assert not refused[0] and s.target[0] == -1


def test_automatic_upshifts_downshifts_and_kicks_down():
    p, table = _box("automatic")
    s = GearboxState.initial(1, gear=3)
    s.since_shift_s[:] = 10.0
    up, down = SKY.gearbox.upshift_rpm, SKY.gearbox.downshift_rpm
    dt = 0.002

    def rpm_at(speed_rad_s):
        return lambda g: np.abs(speed_rad_s * table.total_ratio(g)) / RPM_TO_RAD_S

    shaft_fast = (up + 100) * RPM_TO_RAD_S / table.total_ratio(np.array([3]))
    step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([0]), np.zeros(1),
                 rpm_at(shaft_fast), np.array([30.0]), dt)
    assert s.target[0] == 4 and s.gear[0] == 0  # neutral while shifting
    for _ in range(int(SKY.gearbox.shift_time_s / dt) + 1):
        step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([0]), np.zeros(1),
                     rpm_at(shaft_fast), np.array([30.0]), dt)
    assert s.gear[0] == 4
    s.since_shift_s[:] = 10.0
    shaft_slow = (down - 100) * RPM_TO_RAD_S / table.total_ratio(np.array([4]))
    step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([0]), np.zeros(1),
                 rpm_at(shaft_slow), np.array([10.0]), dt)
    assert s.target[0] == 3
    # Kick-down: full throttle at mid rpm drops a gear if the lower gear has room.
    s = GearboxState.initial(1, gear=4)
    s.since_shift_s[:] = 10.0
    mid = (down + 300.0) * RPM_TO_RAD_S / table.total_ratio(np.array([4]))
    step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([0]), np.zeros(1),
                 rpm_at(mid), np.array([20.0]), dt)
    assert s.target[0] == 4  # part throttle: holds
    step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([0]), np.ones(1),
                 rpm_at(mid), np.array([20.0]), dt)
    assert s.target[0] == 3


def test_manual_sequential_shifts_count_from_the_target():
    p, table = _box()
    s = GearboxState.initial(1, gear=1)
    for _ in range(2):  # two up-shift presses in quick succession: 1 -> 3
        step_gearbox(s, p, table, np.array([GEAR_NONE]), np.array([1]), np.zeros(1),
                     lambda g: np.zeros(1), np.array([10.0]), 0.002)
    assert s.target[0] == 3
