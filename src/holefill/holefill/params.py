"""Declared, validated parameter tables: one frozen dataclass per stage config.

The same dataclass is filled from its defaults, a YAML file, CLI ``--set key=value``
overrides (dotted keys reach nested dataclasses) or ROS parameters, and validates itself in
``__post_init__``. Every failure is a :class:`ConfigError` naming the key and the value.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from holefill.errors import ConfigError

__all__ = [
    "config_from_mapping",
    "config_to_dict",
    "declare_config",
    "flatten",
    "load_config",
    "parse_overrides",
]

T = TypeVar("T")


def parse_overrides(overrides: Iterable[str]) -> dict[str, Any]:
    """``["a.b=1", "name=x"]`` -> ``{"a.b": 1, "name": "x"}`` with YAML-typed values."""
    parsed: dict[str, Any] = {}
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"override {item!r} is not of the form key=value")
        try:
            parsed[key.strip()] = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError as exc:
            raise ConfigError(f"override {item!r}: value is not valid YAML: {exc}") from exc
    return parsed


def flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to dotted keys: ``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Convert a YAML/ROS value to the field's annotated type, or raise ConfigError."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if annotation is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return _coerce(value, option, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: {value!r} does not fit {annotation}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{key}: {value!r} is not one of {list(args)}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], key) for v in value)
        if len(args) != len(value):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, a, key) for v, a in zip(value, args, strict=True))
    if annotation is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    return value


def config_from_mapping(cls: type[T], values: Mapping[str, Any], *, prefix: str = "") -> T:
    """Build dataclass ``cls`` from dotted-key ``values`` over its defaults; reject unknown keys."""
    flat = flatten(values) if any(isinstance(v, Mapping) for v in values.values()) else dict(values)
    known = {name for name, _ in _leaf_fields(cls)}
    unknown = sorted(set(flat) - known)
    if unknown:
        raise ConfigError(f"unknown parameter(s) {', '.join(prefix + u for u in unknown)}; known: {', '.join(sorted(known))}")
    return _build(cls, flat, "", prefix)


def _build(cls: type[T], flat: Mapping[str, Any], path: str, prefix: str) -> T:
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        key = f"{path}{f.name}"
        annotation = hints[f.name]
        if dataclasses.is_dataclass(annotation):
            if any(k.startswith(key + ".") for k in flat):
                kwargs[f.name] = _build(annotation, flat, key + ".", prefix)
        elif key in flat:
            kwargs[f.name] = _coerce(flat[key], annotation, prefix + key)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{prefix}{path.rstrip('.') or cls.__name__}: {exc}") from exc


def _leaf_fields(cls: type, path: str = "") -> list[tuple[str, Any]]:
    hints = typing.get_type_hints(cls)
    leaves: list[tuple[str, Any]] = []
    for f in dataclasses.fields(cls):
        annotation = hints[f.name]
        if dataclasses.is_dataclass(annotation):
            leaves.extend(_leaf_fields(annotation, f"{path}{f.name}."))
        else:
            leaves.append((f"{path}{f.name}", annotation))
    return leaves


def load_config(
    cls: type[T],
    *,
    yaml_path: str | Path | None = None,
    overrides: Iterable[str] = (),
    section: str | None = None,
) -> T:
    """Defaults, then a YAML file (optionally one ``section`` of it), then ``--set`` overrides."""
    values: dict[str, Any] = {}
    if yaml_path is not None:
        file = Path(yaml_path)
        try:
            document = yaml.safe_load(file.read_text(encoding="utf-8")) or {}
        except OSError as exc:
            raise ConfigError(f"{file}: cannot read parameters: {exc.strerror or exc}") from exc
        except yaml.YAMLError as exc:
            raise ConfigError(f"{file}: not valid YAML: {exc}") from exc
        if section is not None:
            document = _ros_section(document, section)
        if not isinstance(document, Mapping):
            raise ConfigError(f"{file}: expected a mapping of parameters")
        values.update(flatten(document))
    values.update(parse_overrides(overrides))
    return config_from_mapping(cls, values)


def _ros_section(document: Any, section: str) -> Any:
    """A section of a parameter file, accepting ROS' ``node: ros__parameters:`` nesting."""
    if not isinstance(document, Mapping) or section not in document:
        return {}
    part = document[section]
    if isinstance(part, Mapping) and "ros__parameters" in part:
        part = part["ros__parameters"]
    return part or {}


def config_to_dict(config: Any) -> dict[str, Any]:
    """A dataclass config as plain JSON/YAML-ready data (tuples become lists)."""
    def plain(value: Any) -> Any:
        if isinstance(value, (tuple, list)):
            return [plain(v) for v in value]
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    return plain(dataclasses.asdict(config))


def declare_config(node: Any, cls: type[T], *, prefix: str = "") -> T:
    """Declare every field of ``cls`` as a ROS parameter of ``node`` and build it validated."""
    from rcl_interfaces.msg import ParameterDescriptor

    defaults = flatten(config_to_dict(cls()))
    values: dict[str, Any] = {}
    for key, annotation in _leaf_fields(cls):
        default = defaults.get(key)
        descriptor = ParameterDescriptor(description=f"{cls.__name__}.{key} ({annotation})", dynamic_typing=True)
        parameter = node.declare_parameter(prefix + key, default, descriptor)
        value = parameter.value
        if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
            value = list(value)
        if value is not None or default is None:
            values[key] = value
    return config_from_mapping(cls, values, prefix=prefix)
