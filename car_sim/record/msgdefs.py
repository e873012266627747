"""Message definitions for the bag: the ``ros2msg`` text of a type with every
nested type it uses, and the type's RIHS01 hash.

A bag carries the definition of each type it holds so that a reader which
does not have our packages installed (Foxglove, rosbags, a colleague's
laptop) can still decode ``car_sim_msgs`` messages.  The ``ros2msg``
encoding (rosbag2 ``docs/message_definition_encoding.md``) is the root
type's ``.msg`` text, then for every type it uses, recursively, a line of 80
``=`` and a line ``MSG: pkg/msg/Type`` followed by that type's ``.msg`` text.

The ``.msg`` files are found where the interface packages install them:
``<prefix>/share/<pkg>/msg/<Type>.msg`` for each prefix in
``AMENT_PREFIX_PATH`` (a sourced ROS system), then the venv's own prefix
(the PyPI wheels install there without setting ``AMENT_PREFIX_PATH``).
Only the standard library is used, so this works without rclpy.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache

from ..model.schema import ConfigError

DELIMITER = "=" * 80 + "\n"

# Built-in field types of the .msg format (rosidl); everything else is a
# message type of some package.
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})

_TYPE_NAME = re.compile(r"^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$")


def normalize(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    m = _TYPE_NAME.match(type_name)
    if not m:
        raise ConfigError("message type", "", type_name, "a name like pkg/msg/Type")
    return f"{m.group(1)}/msg/{m.group(2)}"


def share_dirs(package: str) -> list[str]:
    """Existing ``share/<package>`` directories, the sourced prefixes first."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    out = []
    for prefix in prefixes:
        d = os.path.join(prefix, "share", package)
        if os.path.isdir(d) and d not in out:
            out.append(d)
    return out


def _find(type_name: str, ext: str) -> str | None:
    pkg, _, name = normalize(type_name).split("/")
    for d in share_dirs(pkg):
        path = os.path.join(d, "msg", name + ext)
        if os.path.isfile(path):
            return path
    return None


def field_types(text: str, package: str) -> list[str]:
    """Message types used by the fields of one ``.msg`` text, in order of
    first use, as ``pkg/msg/Type`` (a bare name is of the same package)."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        spec = line.split()[0]
        base = re.sub(r"\[[^\]]*\]$", "", spec)   # float64[], float64[3], float64[<=3]
        base = re.sub(r"<=\d+$", "", base)          # string<=10
        if base in PRIMITIVES:
            continue
        if "/" in base:
            t = normalize(base)
        elif base == "Header":   # the one bare name rosidl maps to another package
            t = "std_msgs/msg/Header"
        else:
            t = f"{package}/msg/{base}"
        if t not in out:
            out.append(t)
    return out


@lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    path = _find(type_name, ".msg")
    if path is None:
        raise ConfigError("message type", "", type_name,
                          "an installed type (no share/<pkg>/msg/<Type>.msg found)")
    with open(path, encoding="utf-8") as f:
        return f.read()


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name``: its own text,
    then each nested type once, depth first."""
    root = normalize(type_name)
    seen = {root}
    parts = [msg_text(root)]

    def add_deps(t: str, depth: int):
        if depth > 50:
            raise ConfigError("message type", "", type_name, "a definition that is not cyclic")
        for dep in field_types(msg_text(t), t.split("/")[0]):
            if dep in seen:
                continue
            seen.add(dep)
            text = msg_text(dep)
            parts.append(f"{DELIMITER}MSG: {dep}\n{text}")
            add_deps(dep, depth + 1)

    add_deps(root, 0)
    # rosbag2 separates the definitions with a line break when a text does
    # not end in one; ours always do after this join.
    return "".join(p if p.endswith("\n") else p + "\n" for p in parts)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash the rosidl generators wrote next to
    the ``.msg`` (``<Type>.json``), or '' where there is none."""
    root = normalize(type_name)
    path = _find(root, ".json")
    if path is None:
        return ""
    try:
        with open(path, encoding="utf-8") as f:
            hashes = json.load(f).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    for h in hashes:
        if h.get("type_name") == root:
            return str(h.get("hash_string", ""))
    return ""
