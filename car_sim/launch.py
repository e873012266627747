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


def _matched(world) -> bool:
    """Every vehicle's wheel_states has its 3 subscribers and its two answer
    topics have a publisher each."""
    for pub in world.state_pubs:
        if pub.get_subscription_count() < 3:
            return False
    for sub in world.subscriptions:
        if sub.topic_name.endswith(("/controls", "/wheel_torques")) and \
                sub.get_publisher_count() < 1:
            return False
    return True


def run_composed(cfg: GraphConfig, discovery_timeout_s: float = 10.0):
    """Run the graph in this process until ``duration_s`` of sim time.
    Returns the world node's trace (if recorded) and the wall time."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    if cfg.duration_s <= 0:
        raise ConfigError("run", "duration_s", cfg.duration_s, "> 0 s for a composed run")
    context = rclpy.Context()
    rclpy.init(context=context)
    world, nodes = build_graph(cfg, context)
    executor = EventsExecutor(context=context)
    for n in nodes:
        executor.add_node(n)
    try:
        t0 = time.monotonic()
        while not _matched(world):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - t0 > discovery_timeout_s:
                raise RuntimeError("the graph's endpoints did not match within "
                                   f"{discovery_timeout_s:g} s")
        wall0 = time.monotonic()
        world.start()
        while not world.done:
            executor.spin_once(timeout_sec=0.1)
        wall = time.monotonic() - wall0
        return {"trace": world.trace, "wall_s": wall, "ticks": world.tick,
                "telemetry": world.sim.telemetry}
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
