"""
A ROS parameter as plain data (:class:`ParameterSpec`) and its one validation, with no ROS in it.

The plant node (quad_plant.plant_parameters), the controller node
(quad_control.controller_parameters) and the table control laws (quad_control.laws.*) each
hold only a table of these; every check is here, so a value is refused with the same one-line
reason wherever it comes from (a ``--ros-args`` override, ``ros2 param set``, a scenario
file). The ROS descriptor of a spec is built in :mod:`quad_msgs_util.ros.parameter_descriptors`.

The default fixes the type (a ROS parameter's type cannot change); ``minimum``/``maximum``
bound a number, ``choices`` a string, ``length`` an array. Reasons quote the value cut to
:data:`MAX_QUOTED` characters, never more (a value may be a file's worth of text).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from typing import Any, Callable, Mapping, Optional, Sequence

#: Characters of a value quoted in a reason.
MAX_QUOTED = 40


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: name, default (hence type), meaning, read-only, range, unit."""

    name: str
    default: Any
    description: str
    read_only: bool = False
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    choices: tuple[str, ...] = ()
    length: Optional[int] = None  # arrays: exact number of entries
    unit: str = ''

    @property
    def type_name(self) -> str:
        """ROS parameter type name of the default (BOOL, INTEGER, DOUBLE, STRING, ...)."""
        return type_name(self.default)

    @property
    def type(self) -> type:  # noqa: A003 - the word a ROS parameter descriptor uses
        """Python type of the default (``float`` for a DOUBLE)."""
        return type(self.default)

    @property
    def short_name(self) -> str:
        """Return the name without its prefix (``roll_rate_p`` of ``pid.roll_rate_p``)."""
        return self.name.split('.', 1)[-1]

    def check(self, value: Any) -> Any:
        """
        Return ``value`` as this parameter's type, or raise a one-line ValueError.

        Lenient where a file is (YAML writes 1 for 1.0): an integer is taken for a DOUBLE,
        a whole float for an INTEGER. The reason has no ``parameter`` prefix.
        """
        wanted = self.type_name
        if not isinstance(value, bool):
            if wanted == 'DOUBLE' and isinstance(value, int):
                value = float(value)
            elif wanted == 'INTEGER' and isinstance(value, float) and value.is_integer():
                value = int(value)
        reason = check_value(self, value)
        if reason:
            raise ValueError(reason[len('parameter '):])
        return value


def type_name(value: Any) -> str:
    """Return the ROS parameter type name of a Python value (``DOUBLE_ARRAY`` for floats)."""
    if isinstance(value, bool):
        return 'BOOL'
    if isinstance(value, int):
        return 'INTEGER'
    if isinstance(value, float):
        return 'DOUBLE'
    if isinstance(value, str):
        return 'STRING'
    if isinstance(value, bytes):
        return 'BYTE_ARRAY'
    if isinstance(value, (list, tuple)) or hasattr(value, 'typecode'):
        items = list(value)
        if not items:
            return 'ARRAY'
        kinds = {type_name(v) for v in items}
        return f'{kinds.pop()}_ARRAY' if len(kinds) == 1 else 'MIXED_ARRAY'
    return 'NOT_SET' if value is None else type(value).__name__.upper()


def quoted(value: Any, limit: int = MAX_QUOTED) -> str:
    """Return ``repr(value)`` on one line, cut to about ``limit`` characters."""
    if hasattr(value, 'typecode'):  # array.array from rclpy
        value = list(value)
    if isinstance(value, (list, tuple)) and len(value) > 8:
        value = list(value[:8]) + ['...']
    text = ' '.join(repr(value).split())
    return text if len(text) <= limit else f'{text[:limit - 3]}...'


def check_value(spec: ParameterSpec, value: Any) -> Optional[str]:
    """Return why ``value`` is not allowed for ``spec`` (one line naming it), or None."""
    head = f'parameter {spec.name} = {quoted(value)}'
    given, wanted = type_name(value), spec.type_name
    if given != wanted:
        hint = f' (write {value}.0)' if (given, wanted) == ('INTEGER', 'DOUBLE') else ''
        return f'{head}: is {given}, must be {wanted}{hint}'
    if wanted in ('DOUBLE', 'INTEGER'):
        if not math.isfinite(value):
            return f'{head}: must be a finite number'
        if spec.minimum is not None and spec.maximum is not None \
                and not spec.minimum <= value <= spec.maximum:
            unit = f' {spec.unit}' if spec.unit else ''
            return f'{head}: out of range [{spec.minimum!r}, {spec.maximum!r}]{unit}'
    if spec.choices and value not in spec.choices:
        return f'{head}: must be one of {", ".join(spec.choices)}'
    if spec.length is not None:
        items = list(value)
        if len(items) != spec.length or not all(math.isfinite(v) for v in items):
            return f'{head}: must be {spec.length} finite numbers'
    return None


def by_name(specs: Sequence[ParameterSpec]) -> dict[str, ParameterSpec]:
    """Return {name: spec} of a table."""
    return {spec.name: spec for spec in specs}


def defaults(specs: Sequence[ParameterSpec]) -> dict[str, Any]:
    """Return {name: default} of a table."""
    return {spec.name: spec.default for spec in specs}


def validated(specs: Sequence[ParameterSpec], current: Mapping[str, Any],
              updates: Mapping[str, Any]) -> dict[str, Any]:
    """
    Return ``current`` with ``updates`` applied, every update checked against ``specs``.

    Raises ValueError naming the first bad or unknown name; ``current`` is never changed,
    so a caller applies the result only once all of it is valid.
    """
    table = by_name(specs)
    merged = dict(current)
    for name, value in updates.items():
        spec = table.get(name)
        if spec is None:
            raise ValueError(f'{name}: unknown parameter; allowed: {", ".join(table)}')
        merged[name] = spec.check(value)
    return merged


def resolving_file(name: str, check: Callable[[Any], Any],
                   default_file: Callable[[], str]) -> Callable[[Any], str]:
    """
    Wrap the check of a file parameter so that the value declared is the file's full path.

    Empty means the installed default (``default_file()``), a relative path is made absolute:
    the node declares the file it reads, so ``ros2 param dump`` shows it and the dumped file
    reloads to the same configuration (it showed ``''``). A default that cannot be found is
    a one-line ValueError naming the parameter.
    """
    def resolve(value: Any) -> str:
        path = check(value)
        if path:
            return os.path.abspath(path)
        try:
            return default_file()
        except (OSError, ValueError) as error:
            raise ValueError(f'parameter {name}: {error}') from None
    return resolve
