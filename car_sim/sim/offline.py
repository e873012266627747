"""Offline simulation (no ROS): the model and the pybullet world stepped
directly, in the same order the node graph uses each tick.

    controls -> powertrain (last tick's driveshaft speed) -> wheel torques
    -> rays, suspension -> tires, wheel spin -> forces on the chassis -> step
"""

from __future__ import annotations

import math

from dataclasses import dataclass

import numpy as np

from ..config import load_surfaces, load_vehicle, load_yaml, resolve_preset
from ..model.fastmath import cross, row_norm
from ..model.aero import downforce, drag_force
from ..model.schema import ConfigError, build
from ..model.surface import SurfaceTable
from ..model.vehicle import VehicleParams
from ..model.vehicle_set import DriverInputs, VehicleSet
from ..world.layout import WorldParams


def load_world(name_or_path: str) -> WorldParams:
    path = resolve_preset("worlds", name_or_path)
    return build(WorldParams, load_yaml(path), source=str(path))


@dataclass
class Telemetry:
    """What one tick produced, per wheel and per vehicle (views, not copies)."""

    fx_n: np.ndarray
    fy_n: np.ndarray
    fz_n: np.ndarray
    drive_nm: np.ndarray
    brake_nm: np.ndarray
    surface_id: np.ndarray
    contact: np.ndarray
    length_m: np.ndarray


class OfflineSim:
    def __init__(self, vehicles: list[VehicleParams] | list[str], world="proving_ground",
                 spawns=None, rate_hz: float = 500.0, gui: bool = False, gear: int = 0):
        from ..world.bullet import BulletWorld  # pybullet only here

        self.vehicles = [load_vehicle(v) if isinstance(v, str) else v for v in vehicles]
        self.world_params = load_world(world) if isinstance(world, str) else world
        self.table = SurfaceTable(load_surfaces())
        self.vs = VehicleSet(self.vehicles, self.table)
        self.state = self.vs.initial_state(gear)
        # physics in DIRECT always; a gui run watches it in a window of its own
        self.world = BulletWorld(self.world_params, self.table, rate_hz=rate_hz)
        self.dt = self.world.dt
        poses = [self.resolve_spawn(s, i) for i, s in enumerate(spawns or [None] * len(vehicles))]
        self.world.add_vehicles(self.vehicles, poses)
        self.n = len(self.vehicles)
        self.t = 0.0
        self.tick = 0
        self.telemetry: Telemetry | None = None
        self.cs = self.world.chassis_state()
        self._steer = np.zeros(self.vs.n_wheels)
        L = self.vs.layout
        self._aero_x = np.array([
            v.axles[-1].x_m + v.aero.downforce_front_share * v.wheelbase_m - v.chassis.cg_x_m
            for v in self.vehicles])
        self._half_rho = 0.5 * self.vs.air_density            # q = half_rho v^2
        self._half_rho_cd_a = self._half_rho * self.vs.drag_area_m2
        self._wheel_vehicle = L.vehicle
        # The live window's visuals (car_sim.world.visuals): only with gui, so
        # a headless run pays one None test per step for them.
        self.gui_view = None
        if gui:
            from ..world.visuals import GuiView
            self.gui_view = GuiView(self.world_params, self.table, self.vehicles)
            self._spin_rad = np.zeros(self.vs.n_wheels)

    def resolve_spawn(self, spawn, index=0):
        """A spawn name of the world, an (x, y, yaw) tuple or its text
        ``"x,y,yaw"`` (m, m, rad; as the world node's ``spawns`` parameter
        carries it), or None (lined up)."""
        if spawn is None:
            names = self.world_params.spawns or {}
            base = names.get("straight") or names.get("origin")
            x, y, yaw = (base.xy_m[0], base.xy_m[1], base.yaw_rad) if base else (0.0, 0.0, 0.0)
            return (x, y - 8.0 * index, yaw)
        if isinstance(spawn, str) and spawn.count(",") == 2:
            try:
                pose = tuple(float(x) for x in spawn.split(","))
            except ValueError:
                pose = None
            if pose is None or not all(math.isfinite(x) for x in pose):
                raise ConfigError(self.world_params.name, "spawns", spawn,
                                  "a spawn name or 'x,y,yaw' with finite numbers (m, m, rad)")
            return pose
        if isinstance(spawn, str):
            spawns = self.world_params.spawns or {}
            if spawn not in spawns:
                raise ConfigError(self.world_params.name, "spawns", spawn,
                                  f"one of {', '.join(sorted(spawns))}")
            s = spawns[spawn]
            return (s.xy_m[0], s.xy_m[1], s.yaw_rad)
        return tuple(float(x) for x in spawn)

    # -- state views --------------------------------------------------------
    def forward_speed(self, cs=None):
        cs = cs or self.cs
        return np.einsum("ij,ij->i", cs.velocity, cs.rotation[:, :, 0])

    def base_link_position(self, cs=None):
        cs = cs or self.cs
        com = np.array(self.world.com_offset)
        return cs.position - np.einsum("vij,vj->vi", cs.rotation, com)

    def yaw(self, cs=None):
        cs = cs or self.cs
        return np.arctan2(cs.rotation[:, 1, 0], cs.rotation[:, 0, 0])

    # -- stepping -----------------------------------------------------------
    def step(self, inputs: DriverInputs):
        """One tick of the whole pipeline, in the node graph's order."""
        vs, s, dt = self.vs, self.state, self.dt
        speed = self.forward_speed(self.cs)
        controls = vs.step_controls(s, inputs, speed, dt)               # input_mapper
        out = vs.step_powertrain(s, controls, speed, dt)                # powertrain
        drive, brake, refl = vs.wheel_torques(s, controls, out,        # drivetrain
                                              np.abs(speed)[self._wheel_vehicle], dt)
        cs0 = self.cs
        wc, res = self.advance(controls.wheel_angle_rad, drive, brake, refl,  # world
                               out.output_torque_nm)
        self.last = (controls, out, wc, res)
        if self.gui_view is not None:
            self._show(controls, wc, cs0)
        return self.last

    def _show(self, controls, wc, cs0):
        """Feed the live window (GUI runs only): spin angles every tick, a
        frame when one is due (the world node feeds its own, with the
        powertrain answers it has)."""
        from ..world.visuals import frames_from_sim

        self._spin_rad += self.state.wheels.omega_rad_s * self.dt
        self.gui_view.tick(self.t, lambda: frames_from_sim(
            self, wc, cs0, controls.wheel_angle_rad, self._spin_rad))

    def advance(self, wheel_angle_rad, drive, brake, reflected, output_torque_nm):
        """The world's part of a tick: rays and suspension, tires and wheel
        spin from the given torques, forces on the chassis, one physics step."""
        vs, s, dt, w = self.vs, self.state, self.dt, self.world
        cs = self.cs
        wc = w.cast_rays(cs, wheel_angle_rad)
        res = vs.step_wheels(s, wc.vx_m_s, wc.vy_m_s, wc.fz_n, wc.surface_id, drive, brake,
                             reflected, output_torque_nm, dt)
        fx = np.where(wc.hit, res.fx_n, 0.0)
        fy = np.where(wc.hit, res.fy_n, 0.0)
        force, torque = self._aero(cs)
        w.apply_and_step(cs, wc, fx, fy, force, torque)
        self.t += dt
        self.tick += 1
        self.cs = w.chassis_state()
        self.telemetry = Telemetry(fx, fy, wc.fz_n, drive, brake, wc.surface_id, wc.hit,
                                   wc.length_m)
        return wc, res

    def _aero(self, cs):
        v = cs.velocity
        speed = row_norm(v)
        drag = drag_force(v, speed, self._half_rho_cd_a)
        down = -downforce(speed, self.vs.downforce_area_m2, self.vs.air_density)[:, None] \
            * cs.rotation[:, :, 2]
        arm = cs.rotation[:, :, 0] * self._aero_x[:, None]
        return drag + down, cross(arm, down)

    def set_speed(self, i: int, speed_m_s: float):
        """Give vehicle ``i`` a forward speed with wheels rolling (no slip)."""
        self.world.set_velocity(i, self.cs.rotation[i, :, 0] * speed_m_s)
        wheels = self._wheel_vehicle == i
        self.state.wheels.omega_rad_s[wheels] = speed_m_s / self.vs.tire.radius_m[wheels]
        self.cs = self.world.chassis_state()

    def settle(self, seconds: float = 1.5, brake: float = 0.0):
        """Let the cars settle on their springs (handbrake on unless told otherwise)."""
        inp = DriverInputs.neutral(self.n, brake=brake)
        inp.handbrake[:] = 1.0
        for _ in range(int(round(seconds / self.dt))):
            self.step(inp)

    def close(self):
        if self.gui_view is not None:
            self.gui_view.close()
        self.world.close()
