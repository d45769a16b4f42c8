"""
The ROS side of quad_msgs_util.parameter_table: a spec's ParameterDescriptor.

One function for every node and every table law, so a parameter's description, range,
allowed values and read-only flag are what its table says wherever it is declared.
"""

from __future__ import annotations

from quad_msgs_util.parameter_table import ParameterSpec
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a spec (meaning with its unit, range, values, read-only)."""
    result = ParameterDescriptor(
        description=f'{spec.description} [{spec.unit}]' if spec.unit else spec.description,
        read_only=spec.read_only)
    if spec.minimum is not None and spec.maximum is not None:
        if spec.type_name == 'INTEGER':
            result.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                                 to_value=int(spec.maximum), step=1)]
        else:
            result.floating_point_range = [FloatingPointRange(from_value=float(spec.minimum),
                                                              to_value=float(spec.maximum))]
    if spec.choices:
        result.additional_constraints = f'one of {", ".join(spec.choices)}'
    return result
