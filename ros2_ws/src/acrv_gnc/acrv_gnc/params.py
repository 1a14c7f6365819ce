"""Flat parameter dictionaries <-> core configuration dataclasses (no rclpy).

The ROS nodes declare one ROS parameter per dataclass field, with the dataclass default, and the
in-process engine reads the same YAML parameter file: both build their cores through
`config_from_params`, so the two schedulers cannot drift apart in configuration.

ROS parameters are scalars, strings or flat lists; so tuples/arrays become lists of doubles
(matrices flattened row-major, restored to the default's shape) and an optional field whose
default is None is written as an empty list.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeVar, cast

import numpy as np

ConfigT = TypeVar("ConfigT")
ParamValue = bool | int | float | str | list[float] | list[int] | list[bool] | list[str]


class ParameterError(ValueError):
    """A parameter is unknown or has a value the configuration cannot take."""


def _to_param(value: Any) -> ParamValue:
    if value is None:
        return []
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()  # type: ignore[no-any-return]
    array = np.asarray(value)
    if array.dtype == np.bool_:
        return [bool(v) for v in array.ravel()]
    if np.issubdtype(array.dtype, np.integer):
        return [int(v) for v in array.ravel()]
    return [float(v) for v in np.asarray(array, dtype=np.float64).ravel()]


def config_to_params(config: Any) -> dict[str, ParamValue]:
    """The init fields of a config dataclass as ROS-compatible parameter values.

    A field that is itself a dataclass is flattened into dotted names (`position.bias`).
    """
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        msg = f"expected a dataclass instance, got {type(config).__name__}"
        raise TypeError(msg)
    out: dict[str, ParamValue] = {}
    for f in dataclasses.fields(config):
        if not f.init:
            continue
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            for key, inner in config_to_params(value).items():
                out[f"{f.name}.{key}"] = inner
        else:
            out[f.name] = _to_param(value)
    return out


def nest_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted names -> nested dicts (`{"position.bias": 1}` -> `{"position": {"bias": 1}}`)."""
    out: dict[str, Any] = {}
    for dotted, value in params.items():
        node = out
        *parents, leaf = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def flatten_params(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> dotted names (inverse of `nest_params`)."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_params(value, f"{name}."))
        else:
            out[name] = value
    return out


def _from_param(name: str, value: Any, default: Any, owner: str) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            msg = f"{owner}.{name} = {value!r}: expected true or false"
            raise ParameterError(msg)
        return value
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if isinstance(default, float) and isinstance(value, (list, tuple)):
                return tuple(float(v) for v in value)  # a scalar field that also takes a vector
            msg = f"{owner}.{name} = {value!r}: expected a number"
            raise ParameterError(msg)
        return type(default)(value) if isinstance(default, float) else int(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            msg = f"{owner}.{name} = {value!r}: expected a string"
            raise ParameterError(msg)
        return value
    if default is None:
        if isinstance(value, (list, tuple)) and len(value) == 0:
            return None
        return tuple(value) if isinstance(value, (list, tuple)) else value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple, np.ndarray)):
        msg = f"{owner}.{name} = {value!r}: expected a list of numbers"
        raise ParameterError(msg)
    if isinstance(value, (list, tuple)) and len(value) == 0 and dataclasses.is_dataclass(default):
        return default
    shape = np.shape(default)
    array = np.asarray(value, dtype=np.float64)
    if array.size == int(np.prod(shape)) and len(shape) > 1:
        array = array.reshape(shape)
    if isinstance(default, np.ndarray):
        return array
    return tuple(array.tolist()) if array.ndim == 1 else tuple(map(tuple, array.tolist()))


def config_from_params(cls: type[ConfigT], params: Mapping[str, Any]) -> ConfigT:
    """Build `cls` from its defaults overridden by `params` (dotted or nested; unknown refused)."""
    return cast(ConfigT, _config_from(cls(), flatten_params(params), cls.__name__))


def _config_from(default: Any, params: Mapping[str, Any], owner: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(default) if f.init}
    nested: dict[str, dict[str, Any]] = {}
    flat: dict[str, Any] = {}
    for dotted, value in params.items():
        head, _, rest = dotted.partition(".")
        if head not in fields:
            msg = f"{owner}: unknown parameter {dotted!r}; allowed: {sorted(fields)}"
            raise ParameterError(msg)
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            flat[head] = value
    values: dict[str, Any] = {}
    for name, value in flat.items():
        values[name] = _from_param(name, value, getattr(default, name), owner)
    for name, inner in nested.items():
        inner_default = getattr(default, name)
        if not dataclasses.is_dataclass(inner_default):
            msg = f"{owner}.{name} is not a group; got sub-keys {sorted(inner)}"
            raise ParameterError(msg)
        values[name] = _config_from(inner_default, inner, f"{owner}.{name}")
    try:
        return dataclasses.replace(default, **values)
    except (TypeError, ValueError) as error:
        msg = f"{owner}: {error}"
        raise ParameterError(msg) from error
