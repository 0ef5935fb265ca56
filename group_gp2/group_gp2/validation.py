"""Checks of the server's inputs: goal requests, odometry and parameter values.

Odometry with a NaN / infinite pose or a zero quaternion is unusable. A goal is rejected with a
reason when a field is NaN or infinite or lies beyond ``max_goal_coordinate``. Every server
parameter is declared with a description (:func:`described`) and is a finite double > 0
(``feedback_rate`` within the assignment's 1-5 Hz), also when it was given as an integer.
"""

from __future__ import annotations

import math
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

FEEDBACK_RATE_RANGE = (1.0, 5.0)
"""Allowed feedback rates (Hz): "no faster than 5 Hz, no slower than 1 Hz"."""


def described(text: str) -> ParameterDescriptor:
    """Describe a parameter; dynamic typing lets ``goal_tolerance:=1`` in (stored as 1.0).

    Args:
        text: What ``ros2 param describe`` shows.

    Returns:
        The descriptor.
    """
    return ParameterDescriptor(description=text, dynamic_typing=True)


def is_positive_finite(value: object) -> bool:
    """Tell whether ``value`` is a real number (an int or float, not a bool), finite and > 0.

    Args:
        value: Any value (a parameter may hold a str, a bool or None).

    Returns:
        True for a finite int or float > 0.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return math.isfinite(value) and value > 0.0


def goal_problem(x: float, y: float, heading: float, max_coordinate: float) -> str | None:
    """Tell what is wrong with a goal, if anything.

    Args:
        x: Goal x (m, odom frame).
        y: Goal y (m, odom frame).
        heading: Final heading (rad).
        max_coordinate: Largest accepted ``|x|`` and ``|y|`` (m).

    Returns:
        None for a valid goal, otherwise the reason it must be rejected.
    """
    if not all(math.isfinite(v) for v in (x, y, heading)):
        return "goal_position.x/y and final_heading must be finite"
    far = [
        f"{name}={value:g}" for name, value in (("x", x), ("y", y)) if abs(value) > max_coordinate
    ]
    if far:
        return (
            f"goal_position {', '.join(far)} m is beyond max_goal_coordinate="
            f"{max_coordinate:g} m (|x| and |y| must not exceed it)"
        )
    return None


def usable_pose(x: float, y: float, qx: float, qy: float, qz: float, qw: float) -> bool:
    """Tell whether an odometry pose can be used: a finite position, a finite non-zero quaternion.

    Args:
        x: Position x (m).
        y: Position y (m).
        qx: Orientation quaternion x.
        qy: Orientation quaternion y.
        qz: Orientation quaternion z.
        qw: Orientation quaternion w.

    Returns:
        False for a NaN / infinite value or the zero quaternion (which scipy rejects).
    """
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    return math.isfinite(x) and math.isfinite(y) and math.isfinite(norm2) and norm2 > 0


def parameter_problem(name: str, value: Any) -> str | None:
    """Check one value of a server parameter (all of them are finite and > 0).

    Args:
        name: The parameter's name.
        value: The value about to be set, of any type (the parameters are dynamically typed).

    Returns:
        None when the value is valid, otherwise a human-readable reason.
    """
    if name == "feedback_rate":
        low, high = FEEDBACK_RATE_RANGE
        if not is_positive_finite(value) or not low <= value <= high:
            return f"parameter 'feedback_rate' must be within [{low}, {high}] Hz, got {value!r}"
    elif not is_positive_finite(value):
        return f"parameter '{name}' must be a finite number > 0, got {value!r}"
    return None


def keep_valid_doubles(node: Node, declared: list[Parameter]) -> dict[str, float]:
    """Keep a node's declared parameters valid doubles, now and on every later change.

    An integer value (``goal_tolerance:=1``) is stored as a double: the overrides now (rclpy
    applies them at declaration, without the pre-set callback) and every later set. A change with
    an invalid value is refused as a whole, with the reason.

    Args:
        node: The node that declared the parameters.
        declared: What ``declare_parameters`` returned.

    Returns:
        Name -> value, kept up to date on every accepted change.

    Raises:
        ValueError: When a value in force is invalid (the reason is logged).
    """
    values = {p.name: p.value for p in declared}

    def as_doubles(parameters: list[Parameter]) -> list[Parameter]:
        """Pre-set callback: replace integer values of the declared parameters by doubles.

        Args:
            parameters: The parameters about to be set.

        Returns:
            The parameters to set.
        """
        return [
            Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            if p.name in values and p.type_ is Parameter.Type.INTEGER
            else p
            for p in parameters
        ]

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        """Validate a change before rclpy applies it.

        Args:
            parameters: The parameters about to be set.

        Returns:
            Success, or failure with the reasons (the previous values stay in force).
        """
        ours = [p for p in parameters if p.name in values]
        errors = [r for r in (parameter_problem(p.name, p.value) for p in ours) if r]
        if errors:
            node.get_logger().error(f"Rejected parameter change: {'; '.join(errors)}")
            return SetParametersResult(successful=False, reason="; ".join(errors))
        updates = {p.name: float(p.value) for p in ours}
        values.update(updates)
        if updates:
            node.get_logger().info(f"Parameters updated: {updates}")
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(as_doubles)
    integers = [p for p in declared if p.type_ is Parameter.Type.INTEGER]
    if integers:
        node.set_parameters(integers)
    current = {p.name: p.value for p in node.get_parameters(list(values))}
    problems = [r for r in (parameter_problem(n, v) for n, v in current.items()) if r]
    if problems:
        message = "Invalid server parameters: " + "; ".join(problems)
        node.get_logger().error(message)
        raise ValueError(message)
    values.update({name: float(value) for name, value in current.items()})
    node.add_on_set_parameters_callback(on_set)
    return values
