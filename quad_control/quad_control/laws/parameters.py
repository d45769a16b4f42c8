"""
Parameter tables of the control laws: data a node declares its ROS parameters from.

Each law module holds a tuple of :class:`quad_msgs_util.parameter_table.ParameterSpec`
(``PARAMETERS``, made with :func:`gain`) naming every gain with its type, default, allowed
range, unit and meaning; the checks are that module's, the same as the nodes' parameters.
The full ROS name is the spec's ``name`` (``pid.roll_rate_p``); the law itself is given the
values under those names, so a node, a scenario file and a test all speak the same names.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from quad_msgs_util.interface import AXIS_NAMES as AXES
from quad_msgs_util.parameter_table import (defaults, ParameterSpec,  # noqa: F401 - re-exported
                                            validated)


def gain(name: str, default: float, minimum: float, maximum: float, unit: str,
         description: str) -> ParameterSpec:
    """Return a law gain's spec: a DOUBLE with its range and unit."""
    return ParameterSpec(name, float(default), description, minimum=minimum, maximum=maximum,
                         unit=unit)


def per_axis(values: Mapping[str, Any], prefix: str, suffix: str) -> tuple[float, ...]:
    """Return the (roll, pitch, yaw) values of ``<prefix>.<axis>_<suffix>``."""
    return tuple(float(values[f'{prefix}.{axis}_{suffix}']) for axis in AXES)


def markdown_table(specs: Sequence[ParameterSpec]) -> str:
    """Render a table as Markdown (docs/CONTROLLERS.md is written from these)."""
    lines = ['| name | type | default | range | unit | meaning |', '|---|---|---|---|---|---|']
    for spec in specs:
        lines.append(f'| `{spec.name}` | {spec.type.__name__} | {spec.default:g} | '
                     f'[{spec.minimum:g}, {spec.maximum:g}] | {spec.unit} | '
                     f'{spec.description} |')
    return '\n'.join(lines)
