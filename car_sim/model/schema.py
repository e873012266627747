"""Strict construction of frozen parameter dataclasses from plain mappings.

Every parameter class in :mod:`car_sim.model` declares its fields with
:func:`param`, which records the SI unit and the admissible range. ``build``
turns a mapping (parsed YAML, a ROS parameter dict) into the dataclass and
refuses, with one :class:`ConfigError` naming the source, the key path, the
value and what was expected, any unknown key, missing field, wrong type,
non-finite number or out-of-range value.

Only the standard library is used here so the model stays importable without
ROS or pybullet.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from typing import Any, Literal, Union, get_args, get_origin


class ConfigError(ValueError):
    """A configuration value was refused.  ``str()`` is one line."""

    def __init__(self, source: str, path: str, value: Any, expected: str):
        self.source = source
        self.path = path
        self.value = value
        self.expected = expected
        super().__init__(str(self))

    def __str__(self) -> str:
        shown = _show(self.value)
        where = f"{self.source}: " if self.source else ""
        key = self.path or "<top level>"
        line = f"{where}{key} = {shown}: expected {self.expected}"
        # One line even if a key or a parser message carries a line break.
        return line.replace("\r", "\\r").replace("\n", "\\n")


class FieldProblem(ValueError):
    """Raised by ``__post_init__`` checks; ``build`` adds source and path."""

    def __init__(self, key: str, value: Any, expected: str):
        self.key = key
        self.value = value
        self.expected = expected
        super().__init__(f"{key} = {_show(value)}: expected {expected}")


_MISSING_VALUE = object()


def _show(value: Any) -> str:
    if value is _MISSING_VALUE:
        return "<missing>"
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= 80 else text[:77] + "..."


def param(
    unit: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    default: Any = dataclasses.MISSING,
    doc: str = "",
):
    """A dataclass field with a unit and an admissible range.

    ``ge``/``gt``/``le``/``lt`` bound numbers, and every element of a tuple of
    numbers.  ``unit`` is written into error messages (``"kg"``, ``"N/m"``,
    ``"1"`` for dimensionless).
    """
    meta = {"unit": unit, "ge": ge, "gt": gt, "le": le, "lt": lt, "doc": doc}
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable default; use a tuple")
    return dataclasses.field(default=default, metadata=meta)


def expected_text(meta: Mapping[str, Any], kind: str = "number") -> str:
    """Human text for a field's unit and range, e.g. ``number in (0, inf) kg``."""
    lo, hi = "-inf", "inf"
    lo_b, hi_b = "(", ")"
    if meta.get("ge") is not None:
        lo, lo_b = _num(meta["ge"]), "["
    if meta.get("gt") is not None:
        lo, lo_b = _num(meta["gt"]), "("
    if meta.get("le") is not None:
        hi, hi_b = _num(meta["le"]), "]"
    if meta.get("lt") is not None:
        hi, hi_b = _num(meta["lt"]), ")"
    unit = meta.get("unit") or ""
    rng = f"{lo_b}{lo}, {hi}{hi_b}"
    return f"{kind} in {rng}" + (f" {unit}" if unit and unit != "1" else "")


def _num(x: float) -> str:
    return f"{x:g}"


def _check_range(value: float, meta: Mapping[str, Any]) -> bool:
    if meta.get("ge") is not None and not value >= meta["ge"]:
        return False
    if meta.get("gt") is not None and not value > meta["gt"]:
        return False
    if meta.get("le") is not None and not value <= meta["le"]:
        return False
    if meta.get("lt") is not None and not value < meta["lt"]:
        return False
    return True


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def build(cls: type, data: Any, source: str = "", path: str = ""):
    """Construct dataclass ``cls`` from mapping ``data``, strictly."""
    if not isinstance(data, Mapping):
        raise ConfigError(source, path, data, f"a mapping of {cls.__name__} fields")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            allowed = ", ".join(sorted(fields))
            raise ConfigError(source, _join(path, str(key)), data[key],
                              f"no such key (allowed: {allowed})")
    kwargs = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(source, sub, _MISSING_VALUE,
                                  f"a value ({_describe(hints[name], f.metadata)})")
            continue
        kwargs[name] = _convert(hints[name], data[name], f.metadata, source, sub)
    try:
        return cls(**kwargs)
    except FieldProblem as exc:
        raise ConfigError(source, _join(path, exc.key), exc.value, exc.expected) from None


def _join(path: str, key: str) -> str:
    if not path:
        return key
    if key.startswith("["):
        return path + key
    return f"{path}.{key}"


def _describe(tp: Any, meta: Mapping[str, Any]) -> str:
    origin = get_origin(tp)
    if tp is float:
        return expected_text(meta)
    if tp is int:
        return expected_text(meta, "integer")
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return "a list of " + _describe(args[0], meta)
        return f"a list of {len(args)} items"
    if origin is Union:
        inner = [a for a in get_args(tp) if a is not type(None)]
        return _describe(inner[0], meta) + " or null"
    if origin is dict:
        return f"a mapping of names to {_describe(get_args(tp)[1], meta)}"
    if _is_dataclass_type(tp):
        return f"a mapping of {tp.__name__} fields"
    return str(tp)


def _convert(tp: Any, value: Any, meta: Mapping[str, Any], source: str, path: str):
    origin = get_origin(tp)
    if origin is Union:
        inner = [a for a in get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(inner[0], value, meta, source, path)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(source, path, value, _describe(tp, meta))
        try:
            x = float(value)
        except OverflowError:  # an integer beyond the float range
            raise ConfigError(source, path, value, _describe(tp, meta)) from None
        if not math.isfinite(x) or not _check_range(x, meta):
            raise ConfigError(source, path, value, _describe(tp, meta))
        return x
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, path, value, _describe(tp, meta))
        if not _check_range(value, meta):
            raise ConfigError(source, path, value, _describe(tp, meta))
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, path, value, "true or false")
        return value
    if tp is str:
        if not isinstance(value, str) or not value:
            raise ConfigError(source, path, value, "a non-empty string")
        return value
    if origin is Literal:
        if value not in get_args(tp) or isinstance(value, bool):
            raise ConfigError(source, path, value, _describe(tp, meta))
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, path, value, _describe(tp, meta))
        if len(args) == 2 and args[1] is Ellipsis:
            item_tps = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ConfigError(source, path, value, _describe(tp, meta))
            item_tps = list(args)
        return tuple(
            _convert(t, v, meta, source, f"{path}[{i}]")
            for i, (t, v) in enumerate(zip(item_tps, value))
        )
    if origin is dict:
        key_tp, val_tp = get_args(tp)
        if not isinstance(value, Mapping):
            raise ConfigError(source, path, value, _describe(tp, meta))
        out = {}
        for k, v in value.items():
            if not isinstance(k, str) or not k:
                raise ConfigError(source, path, k, "non-empty string keys")
            out[k] = _convert(val_tp, v, meta, source, _join(path, k))
        return out
    if _is_dataclass_type(tp):
        return build(tp, value, source, path)
    raise TypeError(f"unsupported field type {tp!r} at {path}")  # programming error


def require(cond: bool, key: str, value: Any, expected: str) -> None:
    """Raise :class:`FieldProblem` unless ``cond``; for ``__post_init__`` checks."""
    if not cond:
        raise FieldProblem(key, value, expected)
