"""The nodes' ROS parameters, declared from one table of :class:`Param` (docs/ros.md lists them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException


_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
          list: ParameterType.PARAMETER_STRING_ARRAY}


class ConfigError(ValueError):
    """A node's parameters are invalid; the message names the parameter and its value."""


@dataclass(frozen=True)
class Param:
    """One parameter: its type is the default's; ``unit`` is appended to the description as ``[unit]``;
    ``range`` (inclusive) becomes the descriptor's integer or floating-point range."""

    name: str
    default: Any
    description: str
    unit: str = ""
    read_only: bool = False
    range: tuple[float, float] | None = None
    constraints: str = ""


def descriptor(p: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of ``p``."""
    d = ParameterDescriptor(name=p.name, type=_TYPES[type(p.default)], read_only=p.read_only,
                            description=p.description + (f" [{p.unit}]" if p.unit else ""),
                            additional_constraints=p.constraints)
    if p.range is not None and isinstance(p.default, int) and not isinstance(p.default, bool):
        d.integer_range = [IntegerRange(from_value=int(p.range[0]), to_value=int(p.range[1]), step=1)]
    elif p.range is not None and isinstance(p.default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(p.range[0]), to_value=float(p.range[1]), step=0.0)]
    return d


def declare_parameters(node: Any, table: tuple[Param, ...]) -> dict[str, Any]:
    """Declare every parameter of ``table`` on ``node``: their values by name; a value of the wrong
    type or out of range is a :class:`ConfigError` naming the parameter."""
    values: dict[str, Any] = {}
    for p in table:
        try:
            values[p.name] = node.declare_parameter(p.name, p.default, descriptor(p)).value
        except InvalidParameterTypeException as exc:
            raise ConfigError(f"parameter {p.name}: wrong type ({exc}); expected {type(p.default).__name__}") from None
        except (InvalidParameterValueException, ParameterException) as exc:
            raise ConfigError(f"parameter {p.name}: invalid value ({exc})") from None
    return values
