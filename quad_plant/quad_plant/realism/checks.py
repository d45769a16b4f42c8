"""
Validation helpers shared by the realism models: one-line errors naming the key.

Every realism parameter is checked where it is built (the config dataclasses call these in
``__post_init__``), so a model built in code is held to the same rules as one parsed from a
scenario file's ``realism:`` mapping.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence


class RealismConfigError(ValueError):
    """A ``realism`` setting is missing, of the wrong type or out of range."""


def finite_number(key: str, value: Any, minimum: float | None = None,
                  maximum: float | None = None, strictly_above: bool = False,
                  strictly_below: bool = False) -> float:
    """Return ``value`` as a float, or raise naming ``key`` and the allowed range."""
    bounds = []
    if minimum is not None:
        bounds.append(f'{">" if strictly_above else ">="} {minimum:g}')
    if maximum is not None:
        bounds.append(f'{"<" if strictly_below else "<="} {maximum:g}')
    allowed = ('a finite number ' + ' and '.join(bounds)).rstrip()
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise RealismConfigError(f'{key} = {value!r}: must be {allowed}')
    number = float(value)
    low = minimum is not None and (number <= minimum if strictly_above else number < minimum)
    high = maximum is not None and (number >= maximum if strictly_below else number > maximum)
    if low or high:
        raise RealismConfigError(f'{key} = {number:g}: must be {allowed}')
    return number


def time_or_infinity(key: str, value: Any) -> float:
    """Return a time [s] >= 0, or infinity (``.inf`` in YAML) for 'never ends'."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value == math.inf:
        return math.inf
    return finite_number(key, value, 0.0)


def integer(key: str, value: Any, minimum: int | None = None,
            maximum: int | None = None) -> int:
    """Return ``value`` as an int (no bool, no float), or raise naming ``key``."""
    allowed = 'an integer' + (f' >= {minimum}' if minimum is not None else '') \
        + (f' and <= {maximum}' if maximum is not None else '')
    if isinstance(value, bool) or not isinstance(value, int) \
            or (minimum is not None and value < minimum) \
            or (maximum is not None and value > maximum):
        raise RealismConfigError(f'{key} = {value!r}: must be {allowed}')
    return value


def boolean(key: str, value: Any) -> bool:
    """Return ``value`` if it is a bool, or raise naming ``key``."""
    if not isinstance(value, bool):
        raise RealismConfigError(f'{key} = {value!r}: must be true or false')
    return value


def choice(key: str, value: Any, allowed: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``allowed``, or raise naming ``key``."""
    if not isinstance(value, str) or value not in allowed:
        raise RealismConfigError(f'{key} = {value!r}: must be one of {", ".join(allowed)}')
    return value


def vector(key: str, value: Any, length: int, minimum: float | None = None) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``length`` finite floats, or raise naming ``key``."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise RealismConfigError(f'{key} = {value!r}: must be a list of {length} finite numbers')
    items = list(value)
    if len(items) != length:
        raise RealismConfigError(f'{key} = {value!r}: must be a list of {length} finite numbers')
    return tuple(finite_number(f'{key}[{i}]', v, minimum) for i, v in enumerate(items))


def mapping(key: str, value: Any) -> Mapping[str, Any]:
    """Return ``value`` as a mapping of settings (``None`` counts as empty), or raise."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise RealismConfigError(
            f'{key} must be a mapping of settings, not {type(value).__name__}')
    return value


def known_keys(key: str, data: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Reject keys not in ``allowed`` (a typo must not silently leave a model off)."""
    allowed = tuple(allowed)
    for name in data:
        if name not in allowed:
            raise RealismConfigError(f'{key}: unknown key {name!r}: allowed keys are '
                                     f'{", ".join(allowed)}')


def whole_steps(key: str, duration: float, physics_step: float, minimum: int = 0) -> int:
    """Return ``duration`` in physics steps; it must be a whole number of them."""
    count = round(duration / physics_step)
    if abs(count * physics_step - duration) > 1e-9 * max(1.0, duration) or count < minimum:
        raise RealismConfigError(
            f'{key} = {duration:g} s: must be a whole number (>= {minimum}) of physics steps '
            f'of {physics_step:g} s')
    return count
