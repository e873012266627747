"""Loading presets from YAML into the model's parameter dataclasses.

Presets are found by name (``skyline_2000gtr`` -> ``config/vehicles/
skyline_2000gtr.yaml``) or by path.  Every failure -- a missing file, a YAML
syntax error, a duplicate key, or any refusal by
:func:`car_sim.model.schema.build` -- is a :class:`ConfigError` whose text is
one line naming the file and the key path.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import yaml

from .model.schema import ConfigError, build
from .model.surface import SurfaceParams
from .model.vehicle import VehicleParams

CONFIG_ENV = "CAR_SIM_CONFIG_DIR"


def config_dir() -> Path:
    """The ``config/`` directory: ``$CAR_SIM_CONFIG_DIR``, the source tree,
    or the installed ``share/car_sim/config``."""
    env = os.environ.get(CONFIG_ENV)
    if env:
        return Path(env)
    source = Path(__file__).resolve().parent.parent / "config"
    if source.is_dir():
        return source
    installed = Path(sys.prefix) / "share" / "car_sim" / "config"
    if installed.is_dir():
        return installed
    try:  # a sourced ROS 2 workspace
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("car_sim")) / "config"
    except Exception:  # noqa: BLE001 - any failure means "not found here"
        return source


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys instead of keeping the last."""


def _mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            mark = key_node.start_mark
            raise ConfigError(f"{mark.name}:{mark.line + 1}", str(key), "<duplicate>",
                              "each key once per mapping")
        seen[key] = True
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def load_yaml(path: Path):
    """Parse a YAML file strictly; errors are one-line ConfigErrors."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(path), "", "<file>", f"a readable file ({exc.strerror})") from None
    try:
        return yaml.load(text, Loader=_make_loader(str(path)))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        raise ConfigError(where, "", "<yaml>", f"valid YAML ({exc.problem})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), "", "<yaml>", f"valid YAML ({exc})") from None


def _make_loader(name: str):
    def factory(stream):
        loader = _StrictLoader(stream)
        loader.name = name
        return loader
    return factory


def _resolve(kind: str, name_or_path: str) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError(str(p), "", "<file>", "an existing preset file")
        return p
    folder = config_dir() / kind
    candidate = folder / f"{name_or_path}.yaml"
    if not candidate.is_file():
        known = sorted(x.stem for x in folder.glob("*.yaml")) if folder.is_dir() else []
        raise ConfigError(kind, "", name_or_path,
                          f"a preset name ({', '.join(known) or 'none found'}) or a YAML path")
    return candidate


def vehicle_names() -> list[str]:
    return sorted(x.stem for x in (config_dir() / "vehicles").glob("*.yaml"))


def load_vehicle(name_or_path: str) -> VehicleParams:
    path = _resolve("vehicles", name_or_path)
    return build(VehicleParams, load_yaml(path), source=str(path))


def load_surfaces(path: str | Path | None = None) -> dict[str, SurfaceParams]:
    """All surfaces of ``surfaces.yaml``: ``{name: SurfaceParams}``."""
    path = Path(path) if path else config_dir() / "surfaces.yaml"
    data = load_yaml(path)
    if not isinstance(data, dict) or "surfaces" not in data or len(data) != 1:
        raise ConfigError(str(path), "", data if not isinstance(data, dict) else list(data),
                          "a mapping with the single key 'surfaces'")
    surfaces = data["surfaces"]
    if not isinstance(surfaces, dict) or not surfaces:
        raise ConfigError(str(path), "surfaces", surfaces, "a non-empty mapping name -> surface")
    return {str(k): build(SurfaceParams, v, source=str(path), path=f"surfaces.{k}")
            for k, v in surfaces.items()}
