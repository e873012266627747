"""Wheel spin, brakes and differentials (thesis eqs. (7)-(12), (19)-(23);
SPEC §6: open diff equal torques, locked diff equal speeds, a braked wheel
never reverses, rolling resistance Crr Fz)."""

import numpy as np
import pytest

from car_sim.config import load_surfaces, load_vehicle
from car_sim.model.surface import SurfaceTable
from car_sim.model.vehicle_set import VehicleSet
from car_sim.model.wheel import (Coupling, TireWheelState, couple, step_tire_wheel,
                                 wheel_inertia)

TABLE = SurfaceTable(load_surfaces())
DRY = TABLE.id_of("dry_asphalt")
ICE = TABLE.id_of("ice")


def skyline_set():
    return VehicleSet([load_vehicle("skyline_2000gtr")], TABLE)


def test_wheel_inertia_is_half_m_r_squared():
    assert wheel_inertia(15.0, 0.31) == pytest.approx(0.5 * 15.0 * 0.31 ** 2)


def test_wheel_in_air_spins_up_at_torque_over_inertia():
    """No load, no brake: alpha = T / I exactly (thesis eq. (8))."""
    vs = skyline_set()
    state = TireWheelState.zeros(4)
    torque = np.array([0.0, 0.0, 100.0, 100.0])
    dt = 0.002
    for _ in range(50):
        step_tire_wheel(state, np.zeros(4), np.zeros(4), np.zeros(4), torque, np.zeros(4),
                        vs.tire, TABLE.gather(np.full(4, DRY)), dt)
    alpha = state.omega_rad_s[2] / (50 * dt)
    assert alpha == pytest.approx(100.0 / vs.tire.inertia_kg_m2[2], rel=1e-9)
    assert state.omega_rad_s[0] == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_braked_wheel_never_reverses(seed):
    """Brake torque opposes spin and at most stops the wheel; a stopped,
    braked wheel stays stopped (thesis WF8), in the air and on the ground."""
    rng = np.random.default_rng(seed)
    vs = skyline_set()
    state = TireWheelState.zeros(4)
    state.omega_rad_s = rng.uniform(-80.0, 80.0, 4)
    sign0 = np.sign(state.omega_rad_s)
    fz = rng.choice([0.0, 3000.0], 4)
    vx = state.omega_rad_s * 0.31 * rng.uniform(0.8, 1.2, 4) * (fz > 0)
    brake = rng.uniform(200.0, 2000.0, 4)
    s = TABLE.gather(np.full(4, DRY))
    stopped_at = np.full(4, -1)
    for k in range(3000):
        step_tire_wheel(state, vx, np.zeros(4), fz, np.zeros(4), brake, vs.tire, s, 0.002)
        w = state.omega_rad_s
        assert np.all(w * sign0 >= 0.0), "a braked wheel reversed"
        newly = (w == 0.0) & (stopped_at < 0)
        stopped_at[newly] = k
        vx = vx * 0.995  # the car slows too
    airborne = fz == 0
    assert np.all(stopped_at[airborne] >= 0)
    assert np.all(state.omega_rad_s[airborne] == 0.0)


def test_free_rolling_wheel_settles_at_minus_crr_fz():
    """Rolling resistance torque Crr Fz r on a free wheel: steady Fx = -Crr Fz."""
    vs = skyline_set()
    state = TireWheelState.zeros(4)
    vx = np.full(4, 20.0)
    state.omega_rad_s = vx / vs.tire.radius_m
    fz = np.full(4, 3000.0)
    s = TABLE.gather(np.full(4, DRY))
    for _ in range(2000):
        res = step_tire_wheel(state, vx, np.zeros(4), fz, np.zeros(4), np.zeros(4), vs.tire, s,
                              0.002)
    crr = TABLE.rolling_resistance[DRY]
    assert res.fx_n == pytest.approx(-crr * fz, rel=1e-3)


def _pair_coupling():
    return Coupling(np.array([0, 1]), np.array([0, 0]), np.array([0, 1]), 1)


def test_locked_differential_gives_equal_speeds():
    """Left wheel on ice, right on asphalt, equal drive torques: locked -> equal omega."""
    vs = skyline_set()
    tire = vs.tire
    state = TireWheelState.zeros(4)
    ids = np.array([DRY, DRY, ICE, DRY])
    vx = np.full(4, 5.0)
    state.omega_rad_s = vx / tire.radius_m
    torque = np.array([0.0, 0.0, 400.0, 400.0])
    coupling = Coupling(np.array([2, 3]), np.array([0, 0]), np.array([0, 1]), 1)
    for _ in range(500):
        step_tire_wheel(state, vx, np.zeros(4), np.full(4, 3000.0), torque, np.zeros(4), tire,
                        TABLE.gather(ids), 0.002, [(coupling, np.array([np.inf]))])
        assert state.omega_rad_s[2] == pytest.approx(state.omega_rad_s[3], rel=1e-12)
    # Without the coupling (open diff) the ice wheel spins up.
    state2 = TireWheelState.zeros(4)
    state2.omega_rad_s = vx / tire.radius_m
    for _ in range(500):
        step_tire_wheel(state2, vx, np.zeros(4), np.full(4, 3000.0), torque, np.zeros(4), tire,
                        TABLE.gather(ids), 0.002)
    assert state2.omega_rad_s[2] > 2 * state2.omega_rad_s[3]


def test_open_differential_gives_equal_torques():
    """Thesis eq. (18): T_wheel = T_out * share * 0.5 on each side."""
    vs = skyline_set()
    from car_sim.model.drivetrain import wheel_torques
    t = wheel_torques(np.array([1000.0]), vs.layout.vehicle, vs.layout.drive_weight)
    assert t.tolist() == [0.0, 0.0, 500.0, 500.0]


def test_limited_slip_transfers_at_most_its_capacity():
    inertia = np.array([1.0, 1.0])
    omega = np.array([100.0, 0.0])
    dt = 0.01
    out = couple(omega, inertia, _pair_coupling(), np.array([50.0]), dt)
    # 50 N*m for 0.01 s on 1 kg*m^2 moves each side 0.5 rad/s
    assert out == pytest.approx([99.5, 0.5])
    # momentum (sum I omega) is conserved by the internal torque
    assert (inertia * out).sum() == pytest.approx((inertia * omega).sum())
