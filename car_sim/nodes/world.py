"""The world node: the pybullet chassis-and-raycast world of every vehicle,
and the owner of simulated time.

Each tick k it publishes ``/clock`` and every vehicle's ``wheel_states``
(stamped for k), then waits until every vehicle has answered ``controls``
and ``wheel_torques`` for tick k, and steps to k+1.  A vehicle whose
answers do not come within ``answer_timeout_s`` (wall clock) is driven in
failsafe for that tick -- no drive torque, full brake, wheels straight --
with one error naming the silent node; lockstep resumes when it answers.
"""

from __future__ import annotations

import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from nav_msgs.msg import Odometry

from car_sim_msgs.msg import Controls, WheelStates, WheelTorques

from ..model.tire import slip_angle_rad
from ..sim.offline import OfflineSim
from . import common


class WorldNode(Node):
    def __init__(self, **kwargs):
        super().__init__("world", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("vehicles", ["skyline_2000gtr"], d(description="preset per car"))
        self.declare_parameter("namespaces", [""], d(description="namespace per car, e.g. car1"))
        self.declare_parameter("spawns", [""], d(description="world spawn name per car ('' = lined up)"))
        self.declare_parameter("world", "proving_ground", d(description="world name or YAML path"))
        self.declare_parameter("rate_hz", 500.0, d(description="physics and lockstep rate [Hz]"))
        self.declare_parameter("answer_timeout_s", 2.0, d(description="wall time to wait [s]"))
        self.declare_parameter("duration_s", 0.0, d(description="stop after this sim time (0 = run)"))
        self.declare_parameter("record", False, d(description="keep per-tick telemetry in memory"))
        self.declare_parameter("trace_file", "", d(description="save that telemetry (.npy) at the end"))
        g = lambda name: self.get_parameter(name).value  # noqa: E731
        presets, names = list(g("vehicles")), list(g("namespaces"))
        if len(names) != len(presets):
            names = [f"car{i + 1}" for i in range(len(presets))] if len(presets) > 1 else [""]
        spawns = [s or None for s in list(g("spawns"))]
        spawns = (spawns + [None] * len(presets))[:len(presets)]
        self.namespaces = names
        self.sim = OfflineSim(presets, g("world"), spawns=spawns, rate_hz=float(g("rate_hz")))
        self.n = self.sim.n
        self.dt_ns = int(round(1e9 / float(g("rate_hz"))))
        self.timeout_s = float(g("answer_timeout_s"))
        self.duration_s = float(g("duration_s"))
        self.trace_file = str(g("trace_file"))
        self.record = bool(g("record")) or bool(self.trace_file)
        self.trace = []
        self.tick = 0
        self.done = False
        self._wheels = [np.nonzero(self.sim._wheel_vehicle == i)[0] for i in range(self.n)]
        self._names = [common.wheel_names(v) for v in self.sim.vehicles]
        self._controls = [None] * self.n
        self._torques = [None] * self.n
        self._failsafe = [False] * self.n
        self._waiting_since = time.monotonic()
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", common.LOCKSTEP_QOS)
        self.state_pubs, self.odom_pubs = [], []
        for i, ns in enumerate(names):
            self.state_pubs.append(self.create_publisher(
                WheelStates, common.topic(ns, common.WHEEL_STATES), common.LOCKSTEP_QOS))
            self.odom_pubs.append(self.create_publisher(
                Odometry, common.topic(ns, "odom"), common.TELEMETRY_QOS))
            self.create_subscription(Controls, common.topic(ns, common.CONTROLS),
                                     lambda m, i=i: self._answer(self._controls, i, m),
                                     common.LOCKSTEP_QOS)
            self.create_subscription(WheelTorques, common.topic(ns, common.WHEEL_TORQUES),
                                     lambda m, i=i: self._answer(self._torques, i, m),
                                     common.LOCKSTEP_QOS)
        self.create_timer(0.05, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._started = False

    # -- lockstep -------------------------------------------------------------
    def start(self):
        """Publish tick 0 (call once every node is up)."""
        if not self._started:
            self._started = True
            self._publish_tick()

    def _answer(self, box, i, m):
        if m.tick != self.tick or self.done:
            return  # a late answer for a tick already stepped (failsafe), or early
        box[i] = m
        if self._failsafe[i] and self._controls[i] is not None and self._torques[i] is not None:
            self._failsafe[i] = False
            self.get_logger().info(f"{self._label(i)}: answers are back, lockstep resumed")
        if all(c is not None for c in self._controls) and all(t is not None for t in self._torques):
            self._step()

    def _watchdog(self):
        if not self._started or self.done:
            return
        if time.monotonic() - self._waiting_since < self.timeout_s:
            return
        for i in range(self.n):
            missing = [name for name, box in (("input_mapper", self._controls),
                                              ("drivetrain", self._torques)) if box[i] is None]
            if missing and not self._failsafe[i]:
                self._failsafe[i] = True
                self.get_logger().error(
                    f"{self._label(i)}: no answer from {', '.join(missing)} for tick {self.tick} "
                    f"within {self.timeout_s:g} s: failsafe (no drive, full brake)")
        self._step()

    def _label(self, i):
        return f"/{self.namespaces[i]}" if self.namespaces[i] else "/"

    def _step(self):
        sim = self.sim
        W = sim.vs.n_wheels
        angle, drive, brake, refl = (np.zeros(W) for _ in range(4))
        out_t = np.zeros(self.n)
        for i in range(self.n):
            w = self._wheels[i]
            c, t = self._controls[i], self._torques[i]
            if c is None or t is None:  # failsafe for this car
                brake[w] = sim.vehicles[i].brakes.max_torque_nm
                continue
            angle[w] = c.wheel_angle_rad
            drive[w] = t.drive_torque_nm
            brake[w] = t.brake_torque_nm
            refl[w] = t.reflected_inertia_kg_m2
            out_t[i] = t.output_torque_nm
        sim.advance(angle, drive, brake, refl, out_t)
        if self.record:
            tel = sim.telemetry
            self.trace.append(np.concatenate([tel.fx_n, tel.fy_n, tel.fz_n,
                                              sim.state.wheels.omega_rad_s]))
        self.tick += 1
        self._controls = [None] * self.n
        self._torques = [None] * self.n
        if self.duration_s > 0 and self.tick * self.dt_ns >= self.duration_s * 1e9 - 1:
            self.done = True
            return
        self._publish_tick()

    def _publish_tick(self):
        sim = self.sim
        stamp = common.tick_time(self.tick, self.dt_ns)
        self.clock_pub.publish(ClockMsg(clock=stamp))
        speed = sim.forward_speed()
        base = sim.base_link_position()
        tel = sim.telemetry
        ws_state = sim.state.wheels
        for i in range(self.n):
            w = self._wheels[i]
            m = WheelStates()
            m.header.stamp = stamp
            m.header.frame_id = f"{self.namespaces[i]}/base_link" if self.namespaces[i] else "base_link"
            m.tick = self.tick
            m.name = self._names[i]
            m.omega_rad_s = ws_state.omega_rad_s[w].tolist()
            m.slip_ratio = ws_state.slip_long[w].tolist()
            m.slip_angle_rad = slip_angle_rad(ws_state.slip_lat[w]).tolist()
            if tel is not None:
                m.fx_n, m.fy_n, m.fz_n = tel.fx_n[w].tolist(), tel.fy_n[w].tolist(), tel.fz_n[w].tolist()
                m.drive_torque_nm, m.brake_torque_nm = tel.drive_nm[w].tolist(), tel.brake_nm[w].tolist()
                m.suspension_length_m = tel.length_m[w].tolist()
                m.contact = [bool(x) for x in tel.contact[w]]
                m.surface = [sim.table.names[k] for k in tel.surface_id[w]]
            m.driveshaft_omega_rad_s = float(sim.state.driveshaft_omega_rad_s[i])
            m.speed_m_s = float(speed[i])
            self.state_pubs[i].publish(m)
            self.odom_pubs[i].publish(self._odom(i, stamp, base[i]))
        self._waiting_since = time.monotonic()

    def _odom(self, i, stamp, base):
        cs = self.sim.cs
        ns = self.namespaces[i]
        o = Odometry()
        o.header.stamp = stamp
        o.header.frame_id = f"{ns}/odom" if ns else "odom"
        o.child_frame_id = f"{ns}/base_link" if ns else "base_link"
        o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z = base.tolist()
        qx, qy, qz, qw = cs.quaternion[i].tolist()
        o.pose.pose.orientation.x, o.pose.pose.orientation.y = qx, qy
        o.pose.pose.orientation.z, o.pose.pose.orientation.w = qz, qw
        R = cs.rotation[i]
        com = self.sim.world.com_offset[i]
        v_base = cs.velocity[i] - np.cross(cs.angular_velocity[i], R @ com)
        v_body, w_body = R.T @ v_base, R.T @ cs.angular_velocity[i]  # twist in base_link
        o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z = v_body.tolist()
        o.twist.twist.angular.x, o.twist.twist.angular.y, o.twist.twist.angular.z = w_body.tolist()
        return o

    def destroy_node(self):
        self.sim.close()
        super().destroy_node()


def endpoints_matched(world: WorldNode) -> bool:
    """Every vehicle's wheel_states has its 3 subscribers (input mapper,
    powertrain, drivetrain) and both answer topics have a publisher."""
    if any(pub.get_subscription_count() < 3 for pub in world.state_pubs):
        return False
    return all(sub.get_publisher_count() >= 1 for sub in world.subscriptions
               if sub.topic_name.endswith(("/" + common.CONTROLS, "/" + common.WHEEL_TORQUES)))


def main(args=None):
    """The world in its own process: wait for the graph, tick until
    ``duration_s`` (or Ctrl-C), save the trace if asked."""

    def body(executor, node):
        t0 = time.monotonic()
        while not endpoints_matched(node):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - t0 > 30.0:
                node.get_logger().error("the graph's endpoints did not match within 30 s")
                raise SystemExit(1)
        node.start()
        while not node.done:
            executor.spin_once(timeout_sec=0.1)
        if node.trace_file:
            np.save(node.trace_file, np.array(node.trace))

    common.run_in_process(WorldNode, body, args)
