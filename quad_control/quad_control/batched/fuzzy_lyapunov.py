"""
The fuzzy-Lyapunov law (:mod:`quad_control.laws.fuzzy_lyapunov`) for N vehicles.

One :class:`~quad_control.fuzzy.batched_system.BatchedFuzzySystem` per axis (roll, pitch,
yaw) with the paper's partial model: e = angle - reference (yaw wrapped), e_dot = body rate -
reference rate, tau = (l U1, l U2, -U3). Each vehicle may dilate every variable of every
axis by its own scale (``fuzzy_scales``), the tuning knob of issue #15; the scalar reference
of a vehicle is ``FuzzyLyapunovLaw(vehicle, systems=scaled_controller_systems(...))``.
"""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np

from quad_control.batched.lyapunov import wrap_angles
from quad_control.fuzzy.batched_system import BatchedFuzzySystem, scaled_fuzzy_system
from quad_control.fuzzy.engine import FuzzySystem
from quad_msgs_util.vehicle_parameters import VehicleParameters

AXES = ('roll', 'pitch', 'yaw')
#: Variables a scale can be given for, per axis: the two inputs and the output.
SCALE_KEYS = ('e', 'e_dot', 'u')

#: One vehicle's scales: {'roll': {'e': 1.2, 'u': 0.8}, ...}; missing keys are 1.
FuzzyScales = Mapping[str, Mapping[str, float]]


def _checked(scales: Optional[FuzzyScales], where: str) -> dict[str, dict[str, float]]:
    out = {axis: dict.fromkeys(SCALE_KEYS, 1.0) for axis in AXES}
    for axis, values in (scales or {}).items():
        if axis not in out:
            raise ValueError(f'{where}: {axis!r}: allowed axes: {", ".join(AXES)}')
        for key, value in values.items():
            if key not in SCALE_KEYS:
                raise ValueError(f'{where}.{axis}: {key!r}: allowed: {", ".join(SCALE_KEYS)}')
            out[axis][key] = float(value)
    return out


def scaled_controller_systems(systems: Mapping[str, FuzzySystem],
                              scales: Optional[FuzzyScales]) -> dict[str, FuzzySystem]:
    """Return the roll/pitch/yaw systems with one vehicle's scales applied (scalar reference)."""
    checked = _checked(scales, 'fuzzy_scales')
    return {axis: scaled_fuzzy_system(systems[axis], [checked[axis]['e'],
                                                      checked[axis]['e_dot']],
                                      checked[axis]['u']) for axis in AXES}


class BatchedFuzzyLyapunovLaw:
    """Body torques (3, N) from three batched fuzzy systems."""

    name = 'fuzzy'

    def __init__(self, vehicles: Sequence[VehicleParameters],
                 systems: Mapping[str, FuzzySystem],
                 fuzzy_scales: Optional[Sequence[Optional[FuzzyScales]]] = None,
                 erfc: str = 'scipy') -> None:
        n = len(vehicles)
        if fuzzy_scales is not None and len(fuzzy_scales) != n:
            raise ValueError(f'fuzzy_scales: {len(fuzzy_scales)} for {n} vehicles: must be '
                             'one (or None) per vehicle')
        per_vehicle = [_checked(s, f'fuzzy_scales[{k}]')
                       for k, s in enumerate(fuzzy_scales or [None] * n)]
        self.count = n
        self.arm = np.array([v.arm_length for v in vehicles], dtype=np.float64)
        self.systems = {}
        for axis in AXES:
            inputs = np.array([[s[axis]['e'] for s in per_vehicle],
                               [s[axis]['e_dot'] for s in per_vehicle]])
            outputs = np.array([s[axis]['u'] for s in per_vehicle])
            self.systems[axis] = BatchedFuzzySystem(systems[axis], n, inputs, outputs, erfc)
        self.no_rule_fired = np.zeros(n, dtype=np.int64)

    def errors(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
               reference_rates: np.ndarray) -> tuple[tuple[np.ndarray, ...], tuple]:
        """Return (e, e_dot) per axis, (N,) each (FuzzyLyapunovLaw.errors)."""
        roll, pitch, yaw = angles
        e = (roll - reference[0], pitch - reference[1], wrap_angles(yaw - reference[2]))
        e_dot = (rates[0] - reference_rates[0], rates[1] - reference_rates[1],
                 rates[2] - reference_rates[2])
        return e, e_dot

    def inputs(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
               reference_rates: np.ndarray) -> np.ndarray:
        """Return the paper's U1 [N], U2 [N], U3 [N m], (3, N)."""
        e, e_dot = self.errors(angles, rates, reference, reference_rates)
        return np.stack([self.systems[axis].evaluate(e[k], e_dot[k])
                         for k, axis in enumerate(AXES)])

    def torques(self, angles: Sequence[np.ndarray], rates: np.ndarray, reference: np.ndarray,
                reference_rates: np.ndarray, cosines: Optional[tuple] = None) -> np.ndarray:
        """Return tau = (l U1, l U2, -U3) [N m], shape (3, N)."""
        u = self.inputs(angles, rates, reference, reference_rates)
        return np.stack([self.arm * u[0], self.arm * u[1], -u[2]])

    def lyapunov(self, angles: Sequence[np.ndarray], rates: np.ndarray,
                 reference: np.ndarray, reference_rates: np.ndarray) -> np.ndarray:
        """Per-axis V = (e^2 + e_dot^2) / 2, (3, N)."""
        e, e_dot = self.errors(angles, rates, reference, reference_rates)
        return np.stack([0.5 * (a * a + b * b) for a, b in zip(e, e_dot)])
