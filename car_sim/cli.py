"""The ``car-sim`` command: one entry point, one subcommand per job.

Errors a user can cause (an unknown preset, a bad value in a YAML file) end
with one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from .model.schema import ConfigError

EXIT_USAGE = 2

# Modules that add their own subcommands (``register(subparsers)``); each
# must import nothing heavy (rclpy, pybullet) at module level.
PLUGIN_MODULES: tuple[str, ...] = ()


def _cmd_check_vehicle(args) -> int:
    from .config import load_surfaces, load_vehicle
    from .model.specsheet import format_sheet, spec_sheet

    vehicle = load_vehicle(args.preset)
    surfaces = load_surfaces()
    if args.surface not in surfaces:
        raise ConfigError("surfaces.yaml", "surfaces", args.surface,
                          f"one of {', '.join(sorted(surfaces))}")
    crr = surfaces[args.surface].rolling_resistance
    sheet = spec_sheet(vehicle, crr)
    sheet["surface"] = args.surface
    if args.json:
        print(json.dumps(sheet, indent=2))
    else:
        print(format_sheet(sheet))
    return 0


def _cmd_list(args) -> int:
    from .config import load_surfaces, vehicle_names

    print("vehicles: " + ", ".join(vehicle_names()))
    print("surfaces: " + ", ".join(load_surfaces()))
    return 0


def _cmd_scenario(args) -> int:
    from .sim.scenarios import Options, run

    if args.speed_kmh is not None and not (0.0 < args.speed_kmh <= 400.0):
        raise ConfigError("--speed-kmh", "", args.speed_kmh, "a speed in (0, 400] km/h")
    if not (1.0 <= args.radius_m <= 200.0):
        raise ConfigError("--radius-m", "", args.radius_m, "a radius in [1, 200] m")
    opts = Options(surface=args.surface, speed_kmh=args.speed_kmh, radius_m=args.radius_m,
                   abs=args.abs, rate_hz=args.rate_hz, gui=args.gui)
    result = run(args.name, args.vehicle, opts)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        from .sim.report import format_result
        print(format_result(result))
    return 0


def _cmd_bench(args) -> int:
    if args.mode != "offline":
        raise ConfigError("--mode", "", args.mode,
                          "offline (the ROS graph modes come with the node graph)")
    if args.cars < 1 or args.cars > 1000:
        raise ConfigError("--cars", "", args.cars, "an integer in [1, 1000]")
    if not (0.0 < args.seconds <= 3600.0):
        raise ConfigError("--seconds", "", args.seconds, "a duration in (0, 3600] s")
    from .sim.bench import format_bench, offline_bench

    result = offline_bench(args.cars, args.seconds, rate_hz=args.rate_hz, vehicle=args.vehicle)
    print(json.dumps(result, indent=2) if args.json else format_bench(result))
    return 0


def _cmd_tour(args) -> int:
    from .sim.tour import format_tour, run_tour

    result = run_tour(args.vehicle, rate_hz=args.rate_hz)
    print(json.dumps(result, indent=2) if args.json else format_tour(result))
    return 0


def _cmd_run(args) -> int:
    import os
    import time

    from .launch import GraphConfig, run_composed, run_processes

    if args.duration is None or args.duration <= 0:
        raise ConfigError("--duration", "", args.duration,
                          "a simulated duration > 0 s (running forever comes with teleop)")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    cfg = GraphConfig(vehicles=args.vehicle or ["skyline_2000gtr"], world=args.world,
                      rate_hz=args.rate_hz, duration_s=args.duration, drive=args.drive or "")
    t0 = time.monotonic()
    if args.mode == "composed":
        r = run_composed(cfg)
        print(f"{r['ticks']} ticks ({args.duration:g} s simulated) in {r['wall_s']:.2f} s wall: "
              f"{args.duration / r['wall_s']:.2f}x real time (composed)")
    else:
        r = run_processes(cfg)
        if r["returncode"] != 0:
            return r["returncode"]
        print(f"{args.duration:g} s simulated in {time.monotonic() - t0:.2f} s wall, start-up "
              "included (processes)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="car-sim",
        description="ROS 2 vehicle simulator with a physical vehicle model.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("check-vehicle", help="validate a vehicle preset and print its spec sheet")
    p.add_argument("preset", help="preset name (see 'car-sim list') or path to a YAML file")
    p.add_argument("--surface", default="dry_asphalt",
                   help="surface whose rolling resistance the top speed uses (default dry_asphalt)")
    p.add_argument("--json", action="store_true", help="print the sheet as JSON (SI fields)")
    p.set_defaults(func=_cmd_check_vehicle)

    p = sub.add_parser("list", help="list vehicle presets and surfaces")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("scenario", help="run one offline scenario (no ROS) and print its figures")
    p.add_argument("name", help="accel, brake, skidpad, topspeed, coastdown, stepsteer, sag, "
                   "hill, surfaces, slalom")
    p.add_argument("--vehicle", default="skyline_2000gtr", help="preset name or YAML path")
    p.add_argument("--surface", default=None, help="surface to run on (default: proving ground)")
    p.add_argument("--speed-kmh", type=float, default=None, help="start/target speed [km/h]")
    p.add_argument("--radius-m", type=float, default=40.0, help="skidpad radius [m]")
    p.add_argument("--abs", choices=["on", "off"], default=None, help="override the preset's ABS")
    p.add_argument("--rate-hz", type=float, default=500.0, help="physics rate (default 500)")
    p.add_argument("--gui", action="store_true", help="watch it in the pybullet window")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI fields)")
    p.set_defaults(func=_cmd_scenario)

    p = sub.add_parser("bench", help="measure simulation speed")
    p.add_argument("--mode", default="offline", help="offline (model + pybullet, no ROS)")
    p.add_argument("--cars", type=int, default=1)
    p.add_argument("--seconds", type=float, default=5.0, help="simulated seconds")
    p.add_argument("--rate-hz", type=float, default=500.0)
    p.add_argument("--vehicle", default="skyline_2000gtr")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("run", help="run the ROS 2 node graph in lockstep")
    p.add_argument("--mode", choices=["composed", "processes"], default="composed")
    p.add_argument("--vehicle", action="append", help="preset (repeat for more cars)")
    p.add_argument("--world", default="proving_ground")
    p.add_argument("--drive", default=None, help="drive programme (config/drives name or path)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds")
    p.add_argument("--rate-hz", type=float, default=500.0)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("tour", help="drive a preset through the proving-ground programme "
                       "offline and print the result table")
    p.add_argument("--vehicle", default="skyline_2000gtr")
    p.add_argument("--rate-hz", type=float, default=500.0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_tour)

    # subcommands that live with their feature: each module's
    # ``register(sub)`` adds its parser(s)
    import importlib
    for module in PLUGIN_MODULES:
        importlib.import_module(module).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"car-sim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
