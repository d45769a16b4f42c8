"""
One scalar law per vehicle for a batched table law (pid, lqr): built once per distinct key.

The batched laws take their gains from the scalar laws themselves (the same validation and
one-line errors, the same derived numbers); vehicles that would build the same law share one.
"""

from __future__ import annotations

from typing import Any, Callable, Hashable, Mapping, Optional, Sequence, TypeVar

from quad_msgs_util.vehicle_parameters import VehicleParameters

Law = TypeVar('Law')
Values = Optional[Mapping[str, Any]]


def parameters_key(vehicle: VehicleParameters, values: Values) -> Hashable:
    """Key of a law that depends on its parameters only (not on the vehicle)."""
    return tuple(sorted((values or {}).items()))


def per_vehicle_laws(vehicles: Sequence[VehicleParameters],
                     parameters: Optional[Sequence[Values]],
                     make: Callable[[VehicleParameters, Values], Law],
                     key: Callable[[VehicleParameters, Values], Hashable] = parameters_key
                     ) -> list[Law]:
    """
    Return ``make(vehicle, values)`` for each vehicle, one law per distinct ``key``.

    ``parameters`` is one mapping (or None: the law's defaults) per vehicle, or None for
    the defaults everywhere; another count is a one-line ValueError.
    """
    n = len(vehicles)
    if parameters is not None and len(parameters) != n:
        raise ValueError(f'parameters: {len(parameters)} for {n} vehicles: must be one '
                         '(or None) per vehicle')
    laws: dict[Hashable, Law] = {}
    chosen = []
    for vehicle, values in zip(vehicles, parameters or [None] * n):
        k = key(vehicle, values)
        if k not in laws:
            laws[k] = make(vehicle, values)  # validates, one-line errors
        chosen.append(laws[k])
    return chosen
