"""Declared, described and validated node parameters.

A node lists its parameters as ``Spec``s; ``declare(node, specs)`` declares each one with a
``ParameterDescriptor`` (description, constraints, numeric range, ``read_only``) and installs
one ``on_set_parameters`` callback that refuses a bad value with a reason naming the rule, so
``ros2 param set /l3/source num_trials -5`` answers "unsuccessful: ..." and changes nothing.
The same check runs on the values a node starts with (``-p`` or a launch file's parameter
file), so a bad start-up value stops the node with that reason.

rclpy itself enforces the type (no dynamic typing), ``read_only`` and the ranges; the callback
adds what a descriptor cannot say: a finite number, one of a set of names, a custom check.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class Spec:
    """One parameter: its default, what it means, and what values it takes.

    ``low``/``high`` bound a number (inclusive; both needed for the descriptor's range);
    ``choices`` lists the allowed strings; ``check`` returns a reason a value is wrong, or
    ``None``. ``read_only``: set once at start-up (a change could not take effect live).
    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    check: Callable[[Any], str | None] | None = None

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        d.type = Parameter.Type.from_parameter_value(self.default).value
        constraints = []
        if self.choices is not None:
            constraints.append("one of " + ", ".join(self.choices))
        if self.low is not None and self.high is not None:
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                constraints.append(f"each element in {self.low}..{self.high}")
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.low), to_value=float(self.high))]
        d.additional_constraints = "; ".join(constraints)
        return d

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not allowed, or ``None``."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be a finite number, got {value}"
        if self.choices is not None and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}; got {value!r}"
        if self.low is not None and self.high is not None:
            values = value if _is_array(value) else [value]
            for v in values:
                if not self.low <= v <= self.high:
                    return f"{self.name} must lie in {self.low}..{self.high}, got {v}"
        return self.check(value) if self.check is not None else None


def _is_array(value: Any) -> bool:
    """An array parameter value (rclpy gives a list, or an ``array.array`` for numbers)."""
    return not isinstance(value, (str, bytes)) and hasattr(value, "__len__")


def declare(node, specs: Sequence[Spec]) -> None:
    """Declare ``specs`` on ``node`` with descriptors and validate every later set."""
    by_name = {s.name: s for s in specs}

    def validate(parameters: list[Parameter]) -> SetParametersResult:
        for p in parameters:
            spec = by_name.get(p.name)
            try:
                reason = spec.problem(p.value) if spec is not None and p.type_ != Parameter.Type.NOT_SET else None
            except Exception as exc:  # a check that cannot judge the value refuses it (never breaks the service)
                reason = f"{p.name}: {exc}"
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(validate)
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())


def namespace_name(value: str) -> str | None:
    """Reason a peer namespace (``source``, ``/l3/target``) is not a valid ROS name, or ``None``."""
    from rclpy.validate_namespace import validate_namespace

    if not value:
        return "a peer namespace must not be empty"
    try:
        validate_namespace(value if value.startswith("/") else "/" + value)
    except Exception as exc:  # rclpy raises InvalidNamespaceException with the rule in its text
        return f"{value!r} is not a valid namespace: {exc}"
    return None
