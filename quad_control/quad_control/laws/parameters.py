"""
Parameter tables of the control laws: data a node declares its ROS parameters from.

Each law module holds a tuple of :class:`ParameterSpec` (``PARAMETERS``) naming every
gain with its type, default, allowed range, unit and meaning. The full ROS name is the
spec's ``name`` (``pid.roll_rate_p``); the law itself is given the values under those
names, so a node, a scenario file and a test all speak the same names.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

AXES = ('roll', 'pitch', 'yaw')


@dataclass(frozen=True)
class ParameterSpec:
    """One law parameter: what a ROS ParameterDescriptor needs, plus its unit."""

    name: str
    type: type  # noqa: A003 - the word a ROS parameter descriptor uses
    default: Any
    minimum: float
    maximum: float
    unit: str
    description: str

    def check(self, value: Any) -> Any:
        """Return ``value`` as this parameter's type, or raise a one-line ValueError."""
        allowed = (f'a {self.type.__name__} in [{self.minimum:g}, {self.maximum:g}]'
                   + (f' {self.unit}' if self.unit else ''))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{self.name} = {value!r}: must be {allowed}')
        if self.type is int and (isinstance(value, float) and not value.is_integer()):
            raise ValueError(f'{self.name} = {value!r}: must be {allowed}')
        number = self.type(value)
        if not (math.isfinite(number) and self.minimum <= number <= self.maximum):
            raise ValueError(f'{self.name} = {value!r}: must be {allowed}')
        return number

    @property
    def short_name(self) -> str:
        """Return the name without the law prefix (``roll_rate_p``)."""
        return self.name.split('.', 1)[-1]


def defaults(specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Return {full name: default} of a table."""
    return {spec.name: spec.default for spec in specs}


def validated(specs: Sequence[ParameterSpec], current: Mapping[str, Any],
              updates: Mapping[str, Any]) -> dict[str, Any]:
    """
    Return ``current`` with ``updates`` applied, every update checked against ``specs``.

    Raises ValueError naming the first bad or unknown name; ``current`` is never changed,
    so a caller applies the result only once all of it is valid.
    """
    by_name = {spec.name: spec for spec in specs}
    merged = dict(current)
    for name, value in updates.items():
        spec = by_name.get(name)
        if spec is None:
            raise ValueError(f'{name}: unknown parameter; allowed: {", ".join(by_name)}')
        merged[name] = spec.check(value)
    return merged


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
