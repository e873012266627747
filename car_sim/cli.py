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
