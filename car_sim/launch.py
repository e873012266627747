"""Launcher for the node graph (there is no ``ros2 launch`` here).

``composed``: every node in one process on one EventsExecutor (SPEC §3).
The world starts ticking once every endpoint of the lockstep is matched.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .model.schema import ConfigError


@dataclass
class GraphConfig:
    vehicles: list = field(default_factory=lambda: ["skyline_2000gtr"])
    world: str = "proving_ground"
    spawns: list = field(default_factory=list)
    rate_hz: float = 500.0
    duration_s: float = 0.0
    drive: str = ""
    record_trace: bool = False
    answer_timeout_s: float = 2.0

    @property
    def namespaces(self):
        return [f"car{i + 1}" for i in range(len(self.vehicles))] if len(self.vehicles) > 1 \
            else [""]


def _params(**kw):
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in kw.items()]


def build_graph(cfg: GraphConfig, context):
    """World + per-vehicle nodes (not spinning yet)."""
    from .nodes.vehicle_nodes import DrivetrainNode, InputMapperNode, PowertrainNode
    from .nodes.world import WorldNode

    world = WorldNode(context=context, parameter_overrides=_params(
        vehicles=list(cfg.vehicles), namespaces=cfg.namespaces,
        spawns=[s or "" for s in (cfg.spawns or [""] * len(cfg.vehicles))],
        world=cfg.world, rate_hz=float(cfg.rate_hz), duration_s=float(cfg.duration_s),
        record=bool(cfg.record_trace), answer_timeout_s=float(cfg.answer_timeout_s)))
    nodes = [world]
    for preset, ns in zip(cfg.vehicles, cfg.namespaces):
        common = dict(vehicle=preset, rate_hz=float(cfg.rate_hz), use_sim_time=True)
        nodes.append(InputMapperNode(context=context, namespace=ns or None,
                                     parameter_overrides=_params(drive=cfg.drive, **common)))
        nodes.append(PowertrainNode(context=context, namespace=ns or None,
                                    parameter_overrides=_params(**common)))
        nodes.append(DrivetrainNode(context=context, namespace=ns or None,
                                    parameter_overrides=_params(**common)))
    return world, nodes


def run_composed(cfg: GraphConfig, discovery_timeout_s: float = 10.0, extra_nodes=None,
                 on_tick=None):
    """Run the graph in this process until ``duration_s`` of sim time.
    Returns the world node's trace (if recorded) and the wall time.

    ``extra_nodes(context) -> list[Node]`` adds nodes of the caller (a test
    probe, a publisher of commands, a recorder) to the same executor; they
    are spun from before the first tick and destroyed at the end.
    ``on_tick(world)`` is called after every ``spin_once`` while ticking."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    from .nodes.world import endpoints_matched

    if cfg.duration_s <= 0:
        raise ConfigError("run", "duration_s", cfg.duration_s, "> 0 s for a composed run")
    context = rclpy.Context()
    rclpy.init(context=context)
    world, nodes = build_graph(cfg, context)
    if extra_nodes is not None:
        nodes += list(extra_nodes(context))
    executor = EventsExecutor(context=context)
    for n in nodes:
        executor.add_node(n)
    try:
        t0 = time.monotonic()
        while not endpoints_matched(world):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - t0 > discovery_timeout_s:
                raise RuntimeError("the graph's endpoints did not match within "
                                   f"{discovery_timeout_s:g} s")
        wall0 = time.monotonic()
        world.start()
        while not world.done:
            executor.spin_once(timeout_sec=0.1)
            if on_tick is not None:
                on_tick(world)
        wall = time.monotonic() - wall0
        return {"trace": world.trace, "wall_s": wall, "ticks": world.tick,
                "telemetry": world.sim.telemetry}
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)


NODE_MODULES = {
    "world": ("car_sim.nodes.world", "main"),
    "input_mapper": ("car_sim.nodes.vehicle_nodes", "main_input_mapper"),
    "powertrain": ("car_sim.nodes.vehicle_nodes", "main_powertrain"),
    "drivetrain": ("car_sim.nodes.vehicle_nodes", "main_drivetrain"),
}


def _ros_param(name, value):
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "[" + ",".join(f"'{x}'" for x in value) + "]"
    elif isinstance(value, str):
        text = f"'{value}'"
    else:
        text = repr(value)
    return ["-p", f"{name}:={text}"]


def process_commands(cfg: GraphConfig, trace_file: str = ""):
    """(name, argv) of every process of the graph: the world, then each
    vehicle's three nodes in its namespace."""
    import sys

    def cmd(node, ns, params):
        module, func = NODE_MODULES[node]
        argv = [sys.executable, "-c", f"import {module} as m; m.{func}()", "--ros-args"]
        if ns:
            argv += ["-r", f"__ns:=/{ns}"]
        for k, v in params.items():
            argv += _ros_param(k, v)
        return argv

    out = [("world", cmd("world", "", dict(
        vehicles=list(cfg.vehicles), namespaces=cfg.namespaces,
        spawns=[s or "" for s in (cfg.spawns or [""] * len(cfg.vehicles))], world=cfg.world,
        rate_hz=float(cfg.rate_hz), duration_s=float(cfg.duration_s),
        answer_timeout_s=float(cfg.answer_timeout_s), trace_file=trace_file)))]
    for preset, ns in zip(cfg.vehicles, cfg.namespaces):
        common = dict(vehicle=preset, rate_hz=float(cfg.rate_hz), use_sim_time=True)
        out.append((f"{ns or ''}/input_mapper", cmd("input_mapper", ns,
                                                    dict(drive=cfg.drive, **common))))
        out.append((f"{ns or ''}/powertrain", cmd("powertrain", ns, common)))
        out.append((f"{ns or ''}/drivetrain", cmd("drivetrain", ns, common)))
    return out


def run_processes(cfg: GraphConfig, trace_file: str = "", timeout_s: float = 600.0):
    """One process per node; returns when the world has run ``duration_s``
    (the others are then stopped with SIGINT, SIGKILL after 5 s)."""
    import signal
    import subprocess

    procs = []
    try:
        for name, argv in process_commands(cfg, trace_file):
            procs.append((name, subprocess.Popen(argv)))
        world = procs[0][1]
        t0 = time.monotonic()
        rc = world.wait(timeout=timeout_s)
        wall = time.monotonic() - t0
        return {"returncode": rc, "wall_s": wall}
    finally:
        for _, p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for _, p in procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
