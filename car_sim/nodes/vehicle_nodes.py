"""The three per-vehicle nodes of the tick: input mapping, powertrain
(engine + clutch + gearbox) and drivetrain (transmission + brakes).

Each holds a one-vehicle :class:`car_sim.model.vehicle_set.VehicleSet` and
only the part of its state that belongs to it, and answers the world's tick
k with a message stamped for tick k.  Callbacks store what arrives; a node
answers as soon as everything it needs for tick k is in.
"""

from __future__ import annotations

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from car_sim_msgs.msg import Controls, DriverInputs, PowertrainState, WheelStates, WheelTorques

from ..config import load_surfaces, load_vehicle
from ..drive import ProgrammePlayer, load_drive
from ..model.gearbox import GEAR_NONE
from ..model.powertrain import PowertrainOutput
from ..model.schema import ConfigError
from ..model.surface import SurfaceTable
from ..model.vehicle_set import Controls as ModelControls
from ..model.vehicle_set import DriverInputs as ModelInputs
from ..model.vehicle_set import VehicleSet
from . import common

_A = np.asarray


class _VehicleNode(Node):
    """Common set-up: the vehicle preset and the tick length as parameters."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self.declare_parameter("vehicle", "skyline_2000gtr", ParameterDescriptor(
            description="vehicle preset name or YAML path"))
        self.declare_parameter("rate_hz", 500.0, ParameterDescriptor(
            description="lockstep tick rate [Hz], as the world's"))
        preset = self.get_parameter("vehicle").value
        rate = float(self.get_parameter("rate_hz").value)
        if not (10.0 <= rate <= 10000.0):
            raise ConfigError(self.get_fully_qualified_name(), "rate_hz", rate,
                              "a rate in [10, 10000] Hz")
        self.vehicle = load_vehicle(preset)
        self.vs = VehicleSet([self.vehicle], SurfaceTable(load_surfaces()))
        self.state = self.vs.initial_state()
        self.dt = 1.0 / rate
        self.dt_ns = int(round(1e9 / rate))

    def header(self, msg, tick):
        msg.header.stamp = common.tick_time(tick, self.dt_ns)
        msg.header.frame_id = "base_link"
        msg.tick = tick
        return msg


def controls_from_msg(m: Controls) -> ModelControls:
    return ModelControls(_A([m.throttle]), _A([m.brake]), _A([m.clutch]), _A([m.handbrake]),
                         _A([m.steer_angle_rad]), _A(m.wheel_angle_rad),
                         _A([m.gear_request], dtype=np.int64), _A([m.shift], dtype=np.int64))


class InputMapperNode(_VehicleNode):
    """Driver inputs (or a drive programme) -> filtered controls of tick k."""

    def __init__(self, **kwargs):
        super().__init__("input_mapper", **kwargs)
        self.declare_parameter("drive", "", ParameterDescriptor(
            description="drive programme (config/drives name or path); empty = teleop"))
        drive = self.get_parameter("drive").value
        self.player = ProgrammePlayer(load_drive(drive), self.dt) if drive else None
        self.inputs = ModelInputs.neutral(1, brake=0.0)
        self._last_tick = -1
        self.pub = self.create_publisher(Controls, common.CONTROLS, common.LOCKSTEP_QOS)
        self.create_subscription(WheelStates, common.WHEEL_STATES, self.on_tick,
                                 common.LOCKSTEP_QOS)
        self.create_subscription(DriverInputs, common.DRIVER_INPUTS, self.on_inputs,
                                 common.COMMAND_QOS)

    def on_inputs(self, m: DriverInputs):
        values = (m.throttle, m.brake, m.clutch, m.handbrake, m.steer)
        if not all(np.isfinite(values)):
            self.get_logger().warn("driver_inputs with a non-finite value ignored",
                                   throttle_duration_sec=2.0)
            return
        i = self.inputs
        i.throttle[:], i.brake[:], i.clutch[:], i.handbrake[:] = (
            np.clip(values[:4], 0.0, 1.0))
        i.steer[:] = np.clip(m.steer, -1.0, 1.0)
        if m.gear_request != DriverInputs.GEAR_NONE:
            i.gear_request[:] = m.gear_request
        if m.shift:
            i.shift[:] = int(np.sign(m.shift))

    def on_tick(self, ws: WheelStates):
        if ws.tick <= self._last_tick:
            return
        self._last_tick = ws.tick
        if self.player is not None:
            p = self.player.at(ws.tick)
            i = self.inputs
            for k in ("throttle", "brake", "clutch", "handbrake", "steer"):
                getattr(i, k)[:] = p[k]
            i.gear_request[:] = p["gear_request"]
            i.shift[:] = p["shift"]
        c = self.vs.step_controls(self.state, self.inputs, _A([ws.speed_m_s]), self.dt)
        m = self.header(Controls(), ws.tick)
        m.gear_request = int(c.gear_request[0])
        m.shift = int(c.shift[0])
        # gear requests and shifts are edges: consumed by this tick
        self.inputs.gear_request[:] = GEAR_NONE
        self.inputs.shift[:] = 0
        m.throttle, m.brake, m.clutch, m.handbrake = (float(c.throttle[0]), float(c.brake[0]),
                                                      float(c.clutch[0]), float(c.handbrake[0]))
        m.steer = float(self.inputs.steer[0])
        m.steer_angle_rad = float(c.steer_angle_rad[0])
        m.wheel_angle_rad = c.wheel_angle_rad.tolist()
        self.pub.publish(m)


class PowertrainNode(_VehicleNode):
    """Controls and driveshaft speed of tick k -> engine, clutch, gearbox."""

    def __init__(self, **kwargs):
        super().__init__("powertrain", **kwargs)
        self._controls = {}
        self._states = {}
        self._done = -1
        self.pub = self.create_publisher(PowertrainState, common.POWERTRAIN_STATE,
                                         common.LOCKSTEP_QOS)
        self.create_subscription(Controls, common.CONTROLS, self.on_controls, common.LOCKSTEP_QOS)
        self.create_subscription(WheelStates, common.WHEEL_STATES, self.on_states,
                                 common.LOCKSTEP_QOS)
        self.create_subscription(WheelTorques, common.WHEEL_TORQUES, self.on_torques,
                                 common.LOCKSTEP_QOS)

    def on_controls(self, m):
        self._controls[m.tick] = m
        self._try(m.tick)

    def on_states(self, m):
        self._states[m.tick] = m
        self._try(m.tick)

    def on_torques(self, m: WheelTorques):
        # traction control's cut, computed by the drivetrain for tick k, is
        # used from tick k + 1 on (as in the offline pipeline)
        self.state.tcs_scale[:] = m.throttle_scale

    def _try(self, tick):
        if tick <= self._done or tick not in self._controls or tick not in self._states:
            return
        c, ws = self._controls.pop(tick), self._states.pop(tick)
        for d in (self._controls, self._states):  # forget anything older
            for k in [k for k in d if k < tick]:
                del d[k]
        self._done = tick
        self.state.driveshaft_omega_rad_s[:] = ws.driveshaft_omega_rad_s
        out = self.vs.step_powertrain(self.state, controls_from_msg(c), _A([ws.speed_m_s]),
                                      self.dt)
        s = self.state.powertrain
        m = self.header(PowertrainState(), tick)
        m.rpm = float(s.rpm[0])
        m.engine_torque_nm = float(out.engine_torque_nm[0])
        m.clutch_torque_nm = float(out.clutch_torque_nm[0])
        m.clutch_engagement = float(out.engagement[0])
        m.clutch_locked = bool(s.locked[0])
        m.gear = int(s.gearbox.gear[0])
        m.target_gear = int(s.gearbox.target[0])
        m.shifting = bool(s.gearbox.shifting[0])
        m.fuel_cut = bool(s.fuel_cut[0])
        m.stalled = bool(s.stalled[0])
        m.throttle = float(s.throttle[0])
        m.total_ratio = float(out.total_ratio[0])
        m.output_torque_nm = float(out.output_torque_nm[0])
        m.reflected_inertia_kg_m2 = float(out.reflected_inertia_kg_m2[0])
        self.pub.publish(m)


class DrivetrainNode(_VehicleNode):
    """Gearbox output, controls and wheel slips of tick k -> wheel torques."""

    def __init__(self, **kwargs):
        super().__init__("drivetrain", **kwargs)
        self._inbox = {"c": {}, "p": {}, "w": {}}
        self._done = -1
        self.pub = self.create_publisher(WheelTorques, common.WHEEL_TORQUES, common.LOCKSTEP_QOS)
        self.create_subscription(Controls, common.CONTROLS,
                                 lambda m: self._put("c", m), common.LOCKSTEP_QOS)
        self.create_subscription(PowertrainState, common.POWERTRAIN_STATE,
                                 lambda m: self._put("p", m), common.LOCKSTEP_QOS)
        self.create_subscription(WheelStates, common.WHEEL_STATES,
                                 lambda m: self._put("w", m), common.LOCKSTEP_QOS)

    def _put(self, kind, m):
        self._inbox[kind][m.tick] = m
        tick = m.tick
        if tick <= self._done or not all(tick in box for box in self._inbox.values()):
            return
        c, p, ws = (self._inbox[k].pop(tick) for k in ("c", "p", "w"))
        for box in self._inbox.values():
            for k in [k for k in box if k < tick]:
                del box[k]
        self._done = tick
        self.state.wheels.slip_long[:] = ws.slip_ratio
        one = _A([0.0])
        out = PowertrainOutput(_A([p.output_torque_nm]), _A([p.reflected_inertia_kg_m2]), one,
                               one, _A([p.total_ratio]), one, np.zeros(1, bool))
        n = self.vs.n_wheels
        drive, brake, refl = self.vs.wheel_torques(self.state, controls_from_msg(c), out,
                                                   np.full(n, abs(ws.speed_m_s)), self.dt)
        m = self.header(WheelTorques(), tick)
        m.drive_torque_nm = drive.tolist()
        m.brake_torque_nm = brake.tolist()
        m.reflected_inertia_kg_m2 = refl.tolist()
        m.output_torque_nm = p.output_torque_nm
        m.throttle_scale = float(self.state.tcs_scale[0])
        self.pub.publish(m)


def main_input_mapper(args=None):
    common.run_in_process(InputMapperNode, args=args)


def main_powertrain(args=None):
    common.run_in_process(PowertrainNode, args=args)


def main_drivetrain(args=None):
    common.run_in_process(DrivetrainNode, args=args)
