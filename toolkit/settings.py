"""Typed settings from plain data (config files, command-line overrides).

``from_mapping(cls, data)`` builds the frozen dataclass ``cls`` from a mapping,
checking every value against its field's annotation — ``int`` (not bool, not 2.5),
``float`` (finite), ``bool``, ``str``, ``Optional[...]``, ``tuple[X, ...]`` and
fixed-length ``tuple[X, Y]``, and nested settings dataclasses (from a mapping) — and
naming unknown keys. Errors say which setting is wrong, what it must be, and where it
came from.
"""

from __future__ import annotations

import dataclasses
import math
import os
import types
import typing
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_describe(a) for a in args) + " (or null)"
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            plural = {int: "integers", float: "numbers", bool: "true/false values", str: "strings"}
            return f"a list of {plural.get(args[0], _describe(args[0]))}"
        return f"a list of {len(args)} values ({', '.join(_describe(a) for a in args)})"
    if dataclasses.is_dataclass(tp):
        return "a mapping of settings"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(tp, str(tp))


def convert(value: Any, tp: Any, name: str) -> Any:
    """``value`` checked and cast to the annotation ``tp`` (``name`` for messages)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return convert(value, a, name)
            except AutosearchError:
                pass
        raise AutosearchError(f"{name} must be {_describe(tp)}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(tp)
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise AutosearchError(f"{name} must be {_describe(tp)}, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(convert(v, args[0], f"{name}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise AutosearchError(f"{name} must be {_describe(tp)}, got {len(value)} value(s): {value!r}")
        return tuple(convert(v, a, f"{name}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise AutosearchError(f"{name} must be a mapping of settings, got {value!r}")
        return from_mapping(tp, value, name)
    if tp is bool:
        if not isinstance(value, bool):
            raise AutosearchError(f"{name} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
                return int(value)
            raise AutosearchError(f"{name} must be an integer, got {value!r}")
        return int(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise AutosearchError(f"{name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise AutosearchError(f"{name} must be a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise AutosearchError(f"{name} must be a string, got {value!r}")
        return value
    return value


def from_mapping(cls: type, data: dict[str, Any], where: str = "") -> Any:
    """An instance of the dataclass ``cls`` from ``data`` (missing keys take defaults)."""
    if not isinstance(data, dict):
        raise AutosearchError(f"{where or cls.__name__} must be a mapping of settings, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(str(k) for k in set(data) - fields)
    if unknown:
        raise AutosearchError(f"unknown setting(s) {', '.join(unknown)} in {where or cls.__name__}; "
                              f"known: {', '.join(sorted(fields))}")
    prefix = f"{where}." if where else ""
    values = {k: convert(v, hints[k], prefix + k) for k, v in data.items()}
    return cls(**values)


def to_plain(obj: Any) -> Any:
    """A settings dataclass (nested) as JSON types: tuples become lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    return obj


def merge(base: dict[str, Any], extra: dict[str, Any], nulls: bool = False) -> dict[str, Any]:
    """``base`` with ``extra`` over it, nested mappings merged key by key; neither is
    changed. None values of ``extra`` are left out (an option not given), unless
    ``nulls`` (``--set KEY=null``: the setting's null, e.g. no warm start)."""
    out = dict(base)
    for key, value in extra.items():
        if value is None and not nulls:
            continue
        if isinstance(value, dict):
            if out.get(key) is not None and not isinstance(out[key], dict):
                raise AutosearchError(f"{key} must be a mapping of settings, got {out[key]!r}")
            out[key] = merge(out.get(key) or {}, value, nulls)
        else:
            out[key] = value
    return out


def parse_sets(items: typing.Sequence[str] | None, option: str = "--set") -> dict[str, Any]:
    """``KEY=VALUE`` overrides (``sim.lidar_beams=72``: dotted keys reach nested
    settings; values read as YAML, so 72 is a number and [1, 4] a list) as a nested
    mapping."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(p.strip() for p in parts):
            raise AutosearchError(f"{option} {item!r}: give KEY=VALUE, e.g. {option} sim.lidar_beams=72")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise AutosearchError(f"{option} {item!r}: the value is not valid YAML") from None
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p.strip(), {})
            if not isinstance(node, dict):
                raise AutosearchError(f"{option} {item!r}: {key} is set twice, as a value and as a mapping")
        node[parts[-1].strip()] = value
    return out


def config_relative(data: dict[str, Any], config: str | os.PathLike | None, keys: typing.Sequence[str]) -> dict[str, Any]:
    """``data`` (read from the file ``config``) with the relative paths under ``keys``
    (dotted; a value may be a path or a list of paths) read beside the config file: a
    path that does not exist there but does from the current folder (a config written
    before paths were read so) is kept as it is."""
    if config is None:
        return data
    folder = Path(config).parent

    def place(value: Any) -> Any:
        if not isinstance(value, str) or not value or Path(value).is_absolute():
            return value
        beside = Path(os.path.normpath(folder / value))
        return value if not beside.exists() and Path(value).exists() else str(beside)

    out = dict(data)
    for key in keys:
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            child = node.get(p)
            if not isinstance(child, dict):
                break
            node[p] = child = dict(child)
            node = child
        else:
            if leaf in node:
                v = node[leaf]
                node[leaf] = [place(x) for x in v] if isinstance(v, list) else place(v)
    return out
