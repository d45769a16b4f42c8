"""
Declare a node's table parameters after checking the start-up overrides (the ROS side).

A node made with ``automatically_declare_parameters_from_overrides=True`` holds every
override as given, with no descriptor, so nothing can fail there. :func:`declare_checked`
then checks each override against the node's table (a bad value is a one-line ValueError
naming the parameter, never rclpy's exception text), undeclares them all and declares the
table with its descriptors and the checked values. One function for the plant and the
controller, so both refuse and declare the same way; what each checks is its own
(``checks``).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from quad_msgs_util.parameter_table import check_value, ParameterSpec
from quad_msgs_util.ros.parameter_descriptors import descriptor
from rclpy.node import Node

#: The parameters rclpy declares on every node: kept as they are.
RCLPY_OWN = ('use_sim_time', 'start_type_description_service')
#: Return the value to declare for an override, or raise a one-line ValueError.
Check = Callable[[Any], Any]


def as_given(spec: ParameterSpec) -> Check:
    """Check a value strictly (:func:`check_value`: no int for a float) and keep it as given."""
    def check(value: Any) -> Any:
        reason = check_value(spec, value)
        if reason:
            raise ValueError(reason)
        return value
    return check


def leniently(spec: ParameterSpec, shorten: Callable[[str], str] = str) -> Check:
    """Check a value as a file is (:meth:`ParameterSpec.check`: 1 for 1.0), shortening why."""
    def check(value: Any) -> Any:
        try:
            return spec.check(value)
        except ValueError as error:
            raise ValueError(f'parameter {shorten(str(error))}') from None
    return check


def declare_checked(node: Node, declared: Iterable[ParameterSpec],
                    checks: Mapping[str, Check]) -> None:
    """
    Check the overrides named in ``checks``, then declare ``declared`` with their descriptors.

    Overrides that are not the node's (``attitude_sim`` gives the plant's and the
    controller's to both nodes) are left undeclared, as rclpy does without automatic
    declaration; rclpy's own parameters (``use_sim_time``, the read-only
    ``start_type_description_service``) stay. An override of a name in ``checks`` that is not
    declared (the plant checks rclpy's own) is checked and nothing more.
    """
    given = node.get_parameters_by_prefix('')
    values = {}
    for name, parameter in given.items():
        check = checks.get(name)
        if check is not None:
            values[name] = check(parameter.value)
    for name in given:
        # rclpy's own stay declared; start_type_description_service was lost (declared as an
        # override, so not read-only) when a dumped parameters file was reloaded.
        if name not in RCLPY_OWN and not node.describe_parameter(name).read_only:
            node.undeclare_parameter(name)
    # The values checked above, not rclpy's copy of the overrides (ignore_override).
    for spec in declared:
        node.declare_parameter(spec.name, values.get(spec.name, spec.default),
                               descriptor(spec), ignore_override=True)
