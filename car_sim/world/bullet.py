"""The pybullet world: chassis bodies, ground, raycast wheels.

This is the only module that imports pybullet.  Per tick, for every wheel of
every vehicle at once:

1. one ``rayTestBatch`` from each wheel's top mount down the body's -z axis
   over ``max_length + radius`` (thesis eq. (1));
2. the hit resolves to a surface (by body); roughness perturbs the length
   deterministically, sink depth lowers the contact on loose ground;
3. suspension force from the spring length and the analytic compression
   rate, tire forces from the model (:class:`car_sim.model.vehicle_set.VehicleSet`);
4. the forces of all wheels and aero are summed into one force and one
   torque per chassis, applied at the centre of mass, and the world steps.

Chassis are single rigid bodies with the preset's mass, inertia and centre
of mass; they collide with each other and with obstacles, not with the rays.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter

import os
import sys

import numpy as np


class _QuietStdout:
    """pybullet prints banners at the C level (``argv[0]=`` at connect on
    stdout, the build time at import on stderr); keep stdout clean for
    ``--json`` output and stderr for real messages.  ``fds`` are the
    descriptors silenced."""

    def __init__(self, fds=(1,)):
        self.fds = fds

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self._null = open(os.devnull, "w")
        self._saved = {fd: os.dup(fd) for fd in self.fds}
        for fd in self.fds:
            os.dup2(self._null.fileno(), fd)

    def __exit__(self, *exc):
        for fd, saved in self._saved.items():
            os.dup2(saved, fd)
            os.close(saved)
        self._null.close()
        return False


with _QuietStdout(fds=(1, 2)):   # an import error still raises, with its message
    import pybullet
from pybullet_utils.bullet_client import BulletClient  # noqa: E402

from ..model.fastmath import cross, row_norm
from ..model.schema import ConfigError
from ..model.surface import SurfaceTable
from ..model.suspension import compression_rate, spring_length, suspension_force
from ..model.vehicle import VehicleParams
from . import roughness
from .layout import WorldParams

# Collision filter groups.  pybullet's rays carry group 1 and the mask we
# give them; the ground answers rays and chassis but not other ground (static
# pairs overlapping cost a lot in the broadphase), chassis collide with the
# ground and with each other, and rays see only the ground.
GROUP_RAY = 1
GROUP_CHASSIS = 2
GROUP_GROUND = 4
PATCH_RAISE_M = 0.002  # patches sit this far above the base ground
DEFAULT_HZ = 500.0


def quat_to_matrix(q):
    """Rotation matrices (N, 3, 3) from pybullet quaternions (N, 4) [x, y, z, w]."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    m = np.empty((len(q), 3, 3))
    m[:, 0, 0] = 1 - 2 * (yy + zz)
    m[:, 0, 1] = 2 * (xy - wz)
    m[:, 0, 2] = 2 * (xz + wy)
    m[:, 1, 0] = 2 * (xy + wz)
    m[:, 1, 1] = 1 - 2 * (xx + zz)
    m[:, 1, 2] = 2 * (yz - wx)
    m[:, 2, 0] = 2 * (xz - wy)
    m[:, 2, 1] = 2 * (yz + wx)
    m[:, 2, 2] = 1 - 2 * (xx + yy)
    return m


# Fields of a rayTestBatch result: (body, link, hit fraction, point, normal).
_BODY = itemgetter(0)
_FRACTION = itemgetter(2)
_POINT = itemgetter(3)
_NORMAL = itemgetter(4)
_flatten = chain.from_iterable


def _floats(items, n, k):
    """(n, k) float array from ``n`` sequences of ``k`` numbers each (flattened
    into one ``np.fromiter``: much cheaper than ``np.array`` on tuples)."""
    return np.fromiter(chain.from_iterable(items), float, n * k).reshape(n, k)


@dataclass
class ChassisState:
    """Per vehicle, world frame: centre-of-mass position and velocities."""

    position: np.ndarray      # (V, 3)
    quaternion: np.ndarray    # (V, 4) x, y, z, w
    rotation: np.ndarray      # (V, 3, 3) body -> world
    velocity: np.ndarray      # (V, 3)
    angular_velocity: np.ndarray  # (V, 3)


@dataclass
class WheelContact:
    """Per wheel results of one tick's rays and forces (world frame)."""

    hit: np.ndarray
    length_m: np.ndarray          # spring length
    compression_rate_m_s: np.ndarray
    fz_n: np.ndarray              # suspension force = normal load
    surface_id: np.ndarray
    point: np.ndarray             # (W, 3) contact point
    normal: np.ndarray            # (W, 3)
    forward: np.ndarray           # (W, 3) wheel heading on the ground
    left: np.ndarray              # (W, 3)
    vx_m_s: np.ndarray            # contact velocity along forward
    vy_m_s: np.ndarray            # contact velocity along left
    mount: np.ndarray             # (W, 3) mount point


class BulletWorld:
    """A pybullet world of one :class:`WorldParams` and many vehicles."""

    def __init__(self, world: WorldParams, surfaces: SurfaceTable, gui: bool = False,
                 rate_hz: float = DEFAULT_HZ, source: str = "world", visual: bool | None = None):
        """``visual`` gives the ground, patches and obstacles their surface
        colours (default: with the GUI only); a DIRECT world renders them
        offscreen (:mod:`car_sim.world.visuals`)."""
        for name in sorted(world.surfaces_used()):
            if name not in surfaces.index:
                raise ConfigError(source, "surface", name,
                                  f"a surface of surfaces.yaml ({', '.join(surfaces.names)})")
        if not (10.0 <= rate_hz <= 10000.0):
            raise ConfigError("world", "rate_hz", rate_hz, "a rate in [10, 10000] Hz")
        self.params = world
        self.surfaces = surfaces
        self.dt = 1.0 / rate_hz
        self.gui = gui
        self.visual = gui if visual is None else bool(visual)
        with _QuietStdout():
            self.client = BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        self.cid = self.client._client
        c = self.client
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -9.80665)
        c.setTimeStep(self.dt)
        c.setPhysicsEngineParameter(numSubSteps=0, deterministicOverlappingPairs=1)
        if gui:
            c.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        self._surface_of_body = {}
        with self.no_rendering():
            self._build_world()
        self.vehicles: list[VehicleParams] = []
        self.bodies: list[int] = []

    @contextmanager
    def no_rendering(self):
        """With the GUI, the window does not draw while bodies are made: each
        new body otherwise waits for a frame (~0.1 s with software OpenGL)."""
        if self.gui:
            self.client.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 0)
        try:
            yield
        finally:
            if self.gui:
                self.client.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 1)

    # -- world ----------------------------------------------------------
    def _color(self, surface: str, obstacle=False):
        if obstacle:
            return [0.9, 0.45, 0.1, 1.0]
        return list(self.surfaces.color_rgba[self.surfaces.id_of(surface)])

    def _static_box(self, surface, center, half, orn=(0, 0, 0, 1), obstacle=False):
        c = self.client
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                  rgbaColor=self._color(surface, obstacle)) if self.visual else -1
        body = c.createMultiBody(0.0, col, vis, basePosition=center, baseOrientation=orn)
        c.setCollisionFilterGroupMask(body, -1, GROUP_GROUND, GROUP_RAY | GROUP_CHASSIS)
        self._surface_of_body[body] = self.surfaces.id_of(surface)
        return body

    def _build_world(self):
        w = self.params
        g = w.ground
        # the flat ground and patches, by body id (an offscreen renderer draws them itself)
        self.flat_bodies = [self._static_box(g.surface, [g.center_m[0], g.center_m[1], -0.5],
                                             [g.size_m[0] / 2, g.size_m[1] / 2, 0.5])]
        c = self.client
        for p in w.patches:
            orn = c.getQuaternionFromEuler([0.0, 0.0, p.yaw_rad])
            self.flat_bodies.append(self._static_box(
                p.surface, [p.center_m[0], p.center_m[1], 0.0],
                [p.size_m[0] / 2, p.size_m[1] / 2, PATCH_RAISE_M], orn))
        for s in w.slopes:
            theta = math.atan(s.grade)
            run, rise, t = s.length_m, s.length_m * s.grade, 0.5
            n = np.array([-math.sin(theta), 0.0, math.cos(theta)])
            mid = np.array([s.start_m[0] + run / 2, s.start_m[1], rise / 2])
            center = mid - n * t / 2
            orn = c.getQuaternionFromEuler([0.0, -theta, 0.0])
            self._static_box(s.surface, center.tolist(),
                             [run / math.cos(theta) / 2, s.width_m / 2, t / 2], orn)
            if s.plateau_m > 0:
                self._static_box(s.surface, [s.start_m[0] + run + s.plateau_m / 2, s.start_m[1],
                                             rise / 2],
                                 [s.plateau_m / 2, s.width_m / 2, rise / 2])
        for b in w.boxes:
            orn = c.getQuaternionFromEuler(list(b.rpy_rad))
            self._static_box(b.surface, list(b.center_m), [x / 2 for x in b.size_m], orn,
                             b.obstacle)
        for h in w.heightfields:
            self._heightfield(h)

    def _heightfield(self, h):
        c = self.client
        rows = int(round(h.size_m[1] / h.cell_m)) + 1
        cols = int(round(h.size_m[0] / h.cell_m)) + 1
        rng = np.random.default_rng(h.seed)
        z = rng.normal(size=(rows, cols))
        for _ in range(3):  # smooth: 3 passes of a 3x3 box filter
            p = np.pad(z, 1, mode="edge")
            z = sum(p[i:i + rows, j:j + cols] for i in range(3) for j in range(3)) / 9.0
        z *= h.amplitude_m / max(np.abs(z).max(), 1e-12)
        # taper to zero at the edges so the field joins the ground
        wy = np.minimum(1.0, np.minimum(np.arange(rows), np.arange(rows)[::-1]) / 4.0)
        wx = np.minimum(1.0, np.minimum(np.arange(cols), np.arange(cols)[::-1]) / 4.0)
        z = z * wy[:, None] * wx[None, :] + h.amplitude_m  # all above the ground plane
        col = c.createCollisionShape(pybullet.GEOM_HEIGHTFIELD, meshScale=[h.cell_m, h.cell_m, 1.0],
                                     heightfieldData=z.ravel().tolist(),
                                     numHeightfieldRows=cols, numHeightfieldColumns=rows)
        zmid = 0.5 * (z.max() + z.min()) - h.amplitude_m
        body = c.createMultiBody(0.0, col, -1, basePosition=[h.center_m[0], h.center_m[1], zmid])
        if self.visual:
            c.changeVisualShape(body, -1, rgbaColor=self._color(h.surface))
        c.setCollisionFilterGroupMask(body, -1, GROUP_GROUND, GROUP_RAY | GROUP_CHASSIS)
        self._surface_of_body[body] = self.surfaces.id_of(h.surface)

    # -- vehicles -------------------------------------------------------
    def add_vehicles(self, vehicles: list[VehicleParams], poses):
        """Create chassis bodies; ``poses`` are (x, y, yaw) of base_link on the ground.

        Each car starts at its unloaded ride height (springs at free length,
        wheels touching) and settles under its weight.
        """
        with self.no_rendering():
            self._add_vehicles(vehicles, poses)

    def _add_vehicles(self, vehicles, poses):
        c = self.client
        self.vehicles = list(vehicles)
        mounts, lengths, radii = [], [], []
        susp = {k: [] for k in ("rest", "k", "c", "fmin", "fmax", "lmin", "bsr", "bsk", "lmax")}
        self.com_offset = []
        for v, (x, y, yaw) in zip(self.vehicles, poses):
            ch = v.chassis
            b = ch.body
            com = np.array([ch.cg_x_m, 0.0, ch.cg_height_m])  # in base_link
            half = [b.length_m / 2, b.width_m / 2, b.height_m / 2]
            col = c.createCollisionShape(
                pybullet.GEOM_BOX, halfExtents=half,
                collisionFramePosition=(np.array([b.center_x_m, 0.0, b.center_z_m]) - com).tolist())
            vis = c.createVisualShape(
                pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.75, 0.1, 0.1, 1.0],
                visualFramePosition=(np.array([b.center_x_m, 0.0, b.center_z_m]) - com).tolist()
            ) if self.gui else -1
            pos, orn = self._spawn_pose(v, com, x, y, yaw)
            body = c.createMultiBody(ch.mass_kg, col, vis, basePosition=pos, baseOrientation=orn)
            c.changeDynamics(body, -1, localInertiaDiagonal=list(ch.inertia_kg_m2),
                             linearDamping=0.0, angularDamping=0.0, lateralFriction=0.6,
                             restitution=0.0)
            c.setCollisionFilterGroupMask(body, -1, GROUP_CHASSIS, GROUP_GROUND | GROUP_CHASSIS)
            self.bodies.append(body)
            self.com_offset.append(com)
            for a in v.axles:
                s = a.suspension
                for side in (1.0, -1.0):
                    mounts.append([a.x_m - com[0], side * a.track_m / 2,
                                   s.rest_length_m + a.tire.radius_m - com[2]])
                    radii.append(a.tire.radius_m)
                    for key, val in (("rest", s.rest_length_m), ("k", s.stiffness_n_m),
                                     ("c", s.damping_n_s_m), ("fmin", s.force_min_n),
                                     ("fmax", s.force_max_n), ("lmin", s.min_length_m),
                                     ("bsr", s.bump_stop_range_m),
                                     ("bsk", s.bump_stop_stiffness_n_m), ("lmax", s.max_length_m)):
                        susp[key].append(val)
        self.mount_local = np.array(mounts)             # (W, 3) from the CoM, body frame
        self.radius = np.array(radii)
        self.susp = {k: np.array(val) for k, val in susp.items()}
        self.wheel_vehicle = np.repeat(np.arange(len(self.vehicles)),
                                       [2 * len(v.axles) for v in self.vehicles])
        self.ray_length = self.susp["lmax"] + self.radius + 0.05
        self.body_surface = np.full(max(self._surface_of_body) + 1 + len(self.bodies), -1)
        for body, sid in self._surface_of_body.items():
            self.body_surface[body] = sid
        # Surface id by hit body id, with the "no hit" id -1 landing on a
        # trailing 0 (misses read surface 0, as before).
        self._surface_by_hit = np.append(self.body_surface, 0)
        self.mass = np.array([v.chassis.mass_kg for v in self.vehicles])
        sink = self.surfaces.sink_depth_m
        self._max_sink = float(sink.max()) if len(sink) else 0.0
        self._ray_reach = self.ray_length + self._max_sink   # cast length per wheel
        counts = np.bincount(self.wheel_vehicle)
        self._wheels_each = int(counts[0]) if np.all(counts == counts[0]) else 0

    def _ground_z(self, x, y):
        hit = self.client.rayTest([x, y, 200.0], [x, y, -10.0])[0]
        return hit[3][2] if hit[0] >= 0 else 0.0

    def chassis_state(self) -> ChassisState:
        """Pose and velocities of every chassis (one pair of pybullet reads each).

        The four arrays are column views of one (V, 13) array.
        """
        cid = self.cid
        get_pose, get_vel = pybullet.getBasePositionAndOrientation, pybullet.getBaseVelocity
        # Per body: ((x, y, z), (qx, qy, qz, qw)) + ((vx, vy, vz), (wx, wy, wz)).
        rows = [get_pose(body, physicsClientId=cid) + get_vel(body, physicsClientId=cid)
                for body in self.bodies]
        n = len(rows)
        a = np.fromiter(_flatten(_flatten(rows)), float, 13 * n).reshape(n, 13)
        pos, quat, vel, ang = a[:, 0:3], a[:, 3:7], a[:, 7:10], a[:, 10:13]
        return ChassisState(pos, quat, quat_to_matrix(quat), vel, ang)

    def ray_endpoints(self, cs: ChassisState):
        """Each wheel's ray: from its top mount down the body's -z axis (W, 3) each."""
        wv = self.wheel_vehicle
        R = cs.rotation.take(wv, axis=0)
        mount = cs.position.take(wv, axis=0) + np.einsum("wij,wj->wi", R, self.mount_local)
        return mount, mount - R[:, :, 2] * self._ray_reach[:, None]

    def cast_rays(self, cs: ChassisState, wheel_angle_rad) -> WheelContact:
        """One ``rayTestBatch`` for all wheels; suspension forces; contact frames."""
        wv = self.wheel_vehicle   # (take: the same gather as fancy indexing, cheaper)
        R = cs.rotation.take(wv, axis=0)                     # (W, 3, 3)
        position, velocity, omega = (a.take(wv, axis=0)
                                     for a in (cs.position, cs.velocity, cs.angular_velocity))
        mount = position + np.einsum("wij,wj->wi", R, self.mount_local)
        up = R[:, :, 2]
        reach = self._ray_reach
        to = mount - up * reach[:, None]
        # pybullet reads numpy arrays directly (as fast as lists, without
        # building the lists first).
        results = pybullet.rayTestBatch(mount, to, collisionFilterMask=GROUP_GROUND,
                                        physicsClientId=self.cid)
        n = len(results)
        body = np.fromiter(map(_BODY, results), np.int64, n)
        fraction = np.fromiter(map(_FRACTION, results), float, n)
        normal = _floats(map(_NORMAL, results), n, 3)
        hit = body >= 0
        sid = self._surface_by_hit[body]
        s = self.surfaces
        dist = fraction * reach
        dist = dist + s.sink_depth_m[sid]
        rough_m = s.roughness_m[sid]
        if rough_m.any():  # else the perturbation is exactly zero: skip the noise
            point = _floats(map(_POINT, results), n, 3)
            dist = dist + rough_m * roughness.noise(point[:, 0], point[:, 1],
                                                    self.params.roughness_seed)
        sp = self.susp
        length, contact = spring_length(hit, dist, self.radius, sp["lmax"])
        rate = compression_rate(velocity + cross(omega, mount - position), up)
        fz = suspension_force(length, rate, contact, sp["rest"], sp["k"], sp["c"], sp["fmin"],
                              sp["fmax"], sp["lmin"], sp["bsr"], sp["bsk"])
        # Contact point below the mount along the ray; wheel frame on the ground.
        point = mount - up * (length + self.radius)[:, None]
        normal = np.where(contact[:, None], normal, up)
        ca, sa = np.cos(wheel_angle_rad), np.sin(wheel_angle_rad)
        heading = R[:, :, 0] * ca[:, None] + R[:, :, 1] * sa[:, None]
        fwd = heading - np.einsum("ij,ij->i", heading, normal)[:, None] * normal
        fwd /= row_norm(fwd)[:, None]
        left = cross(normal, fwd)
        v_contact = velocity + cross(omega, point - position)
        vx = np.einsum("ij,ij->i", v_contact, fwd)
        vy = np.einsum("ij,ij->i", v_contact, left)
        return WheelContact(contact, length, rate, fz, sid, point, normal, fwd, left, vx, vy,
                            mount)

    def apply_and_step(self, cs: ChassisState, wc: WheelContact, fx, fy, extra_force=None,
                       extra_torque=None):
        """Sum the ground's reaction at every contact -- the normal load along
        the ground normal, tire forces in the contact plane -- into one force
        and torque per chassis; step.

        The thesis pushed along the mount's up axis; with the body pitched
        (unequal sag, braking) that axis leans, and the spring force would
        gain a horizontal part the ground never supplies (a parked car would
        drive itself).  The linkage carries that part; the ground reacts
        along its normal.
        """
        f = (wc.normal * wc.fz_n[:, None] + wc.forward * fx[:, None] + wc.left * fy[:, None])
        tau = cross(wc.point - cs.position.take(self.wheel_vehicle, axis=0), f)
        force = self._per_vehicle_sum(f)
        torque = self._per_vehicle_sum(tau)
        if extra_force is not None:
            force += extra_force
        if extra_torque is not None:
            torque += extra_torque
        cid = self.cid
        apply_f, apply_t = pybullet.applyExternalForce, pybullet.applyExternalTorque
        frame = pybullet.WORLD_FRAME
        for body, fi, ti, pi in zip(self.bodies, force.tolist(), torque.tolist(),
                                    cs.position.tolist()):
            apply_f(body, -1, fi, pi, frame, physicsClientId=cid)
            apply_t(body, -1, ti, frame, physicsClientId=cid)
        pybullet.stepSimulation(physicsClientId=cid)
        return force, torque

    def _per_vehicle_sum(self, rows):
        """(V, 3) sums of each vehicle's wheel rows, added in wheel order (the
        bits ``np.add.at`` gives, at a fraction of its cost)."""
        n = len(self.bodies)
        if self._wheels_each:  # all alike: a reduction over a middle axis adds in order
            return rows.reshape(n, self._wheels_each, 3).sum(axis=1)
        out = np.empty((n, 3))
        for k in range(3):
            out[:, k] = np.bincount(self.wheel_vehicle, weights=rows[:, k], minlength=n)
        return out

    def set_velocity(self, i, linear_m_s, angular_rad_s=(0.0, 0.0, 0.0)):
        """Set vehicle ``i``'s CoM velocity (world frame)."""
        pybullet.resetBaseVelocity(self.bodies[i], list(linear_m_s), list(angular_rad_s),
                                   physicsClientId=self.cid)

    def _spawn_pose(self, v: VehicleParams, com, x, y, yaw):
        """CoM position and orientation for base_link at (x, y, yaw) on the
        ground, pitched to the ground under the front and rear axles (on a
        slope a level body would sit in the incline)."""
        cy, sy = math.cos(yaw), math.sin(yaw)
        L = v.wheelbase_m
        z_rear = self._ground_z(x, y)
        x_front = x + cy * v.axles[0].x_m
        y_front = y + sy * v.axles[0].x_m
        pitch = math.atan2(self._ground_z(x_front, y_front) - z_rear, L)
        orn = self.client.getQuaternionFromEuler([0.0, -pitch, yaw])
        R = np.array(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        base = np.array([x, y, z_rear])
        return (base + R @ com).tolist(), orn

    def reset_vehicle(self, i, x, y, yaw, speed_m_s=0.0):
        """Place vehicle ``i``'s base_link at (x, y, yaw) at unloaded ride
        height, pitched to the ground, moving forward at ``speed_m_s``."""
        c = self.client
        pos, orn = self._spawn_pose(self.vehicles[i], self.com_offset[i], x, y, yaw)
        c.resetBasePositionAndOrientation(self.bodies[i], pos, orn)
        fwd = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 0] * speed_m_s
        c.resetBaseVelocity(self.bodies[i], fwd.tolist(), [0, 0, 0])

    def close(self):
        try:
            self.client.disconnect()
        except pybullet.error:
            pass


def bare_loop(world: BulletWorld, ticks: int, phase_s: dict | None = None) -> float:
    """The pybullet calls of ``ticks`` offline ticks without the model: the
    floor a benchmark compares the full tick against.  Returns wall seconds.

    Per tick, as :class:`car_sim.sim.offline.OfflineSim` does: a pose and a
    velocity read per chassis, one ``rayTestBatch`` with one ray per wheel
    (from the mounts at the starting pose, so they hit the ground), one force
    and one torque per chassis, and a step.  The force holds each chassis up
    against gravity, so the cars float where they were placed instead of
    dropping onto the ground (no contacts to solve, as with cars riding on
    their rays).

    With ``phase_s`` (a dict) the phases are timed separately and their
    seconds added to it under ``state``, ``rays``, ``apply`` and ``step``;
    that costs a few timer calls per tick, so time the totals without it.
    """
    from time import perf_counter

    cid = world.cid
    cs = world.chassis_state()
    ray_from, ray_to = world.ray_endpoints(cs)   # arrays, as cast_rays passes them
    g = -world.client.getPhysicsEngineParameters()["gravityAccelerationZ"]
    bodies = list(world.bodies)
    # (body, force holding it up, point of application = its centre of mass)
    held = list(zip(bodies, ([0.0, 0.0, m * g] for m in world.mass.tolist()),
                    cs.position.tolist()))
    zero = [0.0, 0.0, 0.0]
    get_pose, get_vel = pybullet.getBasePositionAndOrientation, pybullet.getBaseVelocity
    ray_batch, step = pybullet.rayTestBatch, pybullet.stepSimulation
    apply_f, apply_t = pybullet.applyExternalForce, pybullet.applyExternalTorque
    frame = pybullet.WORLD_FRAME

    t_start = perf_counter()
    if phase_s is None:
        for _ in range(ticks):
            for body in bodies:
                get_pose(body, physicsClientId=cid)
                get_vel(body, physicsClientId=cid)
            ray_batch(ray_from, ray_to, collisionFilterMask=GROUP_GROUND, physicsClientId=cid)
            for body, f, p in held:
                apply_f(body, -1, f, p, frame, physicsClientId=cid)
                apply_t(body, -1, zero, frame, physicsClientId=cid)
            step(physicsClientId=cid)
        return perf_counter() - t_start

    for name in ("state", "rays", "apply", "step"):
        phase_s.setdefault(name, 0.0)
    for _ in range(ticks):
        t0 = perf_counter()
        for body in bodies:
            get_pose(body, physicsClientId=cid)
            get_vel(body, physicsClientId=cid)
        t1 = perf_counter()
        ray_batch(ray_from, ray_to, collisionFilterMask=GROUP_GROUND, physicsClientId=cid)
        t2 = perf_counter()
        for body, f, p in held:
            apply_f(body, -1, f, p, frame, physicsClientId=cid)
            apply_t(body, -1, zero, frame, physicsClientId=cid)
        t3 = perf_counter()
        step(physicsClientId=cid)
        t4 = perf_counter()
        phase_s["state"] += t1 - t0
        phase_s["rays"] += t2 - t1
        phase_s["apply"] += t3 - t2
        phase_s["step"] += t4 - t3
    return perf_counter() - t_start
