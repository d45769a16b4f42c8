"""
Motor and propeller faults, each active over [start, end) of simulated time.

Kinds (``motor`` is 1..4: front, right, rear, left, as in docs/PHYSICS.md):

* ``efficiency``: the motor gives ``scale`` (0..1) of its electromagnetic torque
  ``k_t / R (u - k_w w_m)``, as a worn motor or a weak ESC does (torque scale).
* ``dead``: no current at all (ESC off, open circuit): torque scale 0; the propeller spins
  down under its own drag.
* ``stuck``: the ESC stops taking commands: the motor keeps the voltage it was applying at
  the fault's first physics step (lock-in-place, the classic stuck-actuator fault).
* ``propeller``: a damaged propeller: its thrust coefficient is scaled by ``thrust_scale``
  and its drag-torque coefficient by ``drag_scale`` (T_i = s_T b w_i^2, Q_i = s_Q d w_i^2).

Faults are injected from the scenario file (``realism.faults``, a list), not at run time: a
list in the file is recorded with the run and replays identically, which a service call
would not. Times are converted to whole physics steps (a start or end between two steps is
an error, as for the IMU delay), so a fault starts at the same step in every run. Several
faults on one motor multiply their scales.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np

from quad_plant.realism.checks import (choice, finite_number, integer, known_keys, mapping,
                                       RealismConfigError, time_or_infinity, whole_steps)

KEY = 'realism.faults'
KINDS = ('efficiency', 'dead', 'stuck', 'propeller')
_EXTRA_KEYS = {'efficiency': ('scale',), 'dead': (), 'stuck': (),
               'propeller': ('thrust_scale', 'drag_scale')}


@dataclass(frozen=True)
class MotorFault:
    """One fault of one motor over [start, end) seconds of simulated time."""

    kind: str
    motor: int
    start: float
    end: float = math.inf
    scale: float = 1.0
    thrust_scale: float = 1.0
    drag_scale: float = 1.0
    key: str = KEY

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        choice(f'{self.key}.kind', self.kind, KINDS)
        integer(f'{self.key}.motor', self.motor, 1, 4)
        finite_number(f'{self.key}.start', self.start, 0.0)
        time_or_infinity(f'{self.key}.end', self.end)
        if self.end <= self.start:
            raise RealismConfigError(f'{self.key}.end = {self.end:g}: must be > start '
                                     f'= {self.start:g} (or .inf for never)')
        finite_number(f'{self.key}.scale', self.scale, 0.0, 1.0)
        finite_number(f'{self.key}.thrust_scale', self.thrust_scale, 0.0, 1.0)
        finite_number(f'{self.key}.drag_scale', self.drag_scale, 0.0, 2.0)

    @classmethod
    def from_mapping(cls, data: Any, key: str) -> 'MotorFault':
        """Parse one entry of ``realism.faults``: kind, motor, start, [end], kind's scales."""
        data = mapping(key, data)
        kind = choice(f'{key}.kind', data.get('kind'), KINDS)
        known_keys(key, data, ('kind', 'motor', 'start', 'end') + _EXTRA_KEYS[kind])
        for needed in ('motor', 'start') + _EXTRA_KEYS[kind][:1]:
            if needed not in data:
                raise RealismConfigError(f'{key}: missing key {needed!r} (a {kind!r} fault needs '
                                         f'{", ".join(("motor", "start") + _EXTRA_KEYS[kind])})')
        values = dict(data)
        if values.get('end') is None:
            values['end'] = math.inf
        return cls(key=key, **values)

    @property
    def description(self) -> str:
        """Human-readable one-liner for /diagnostics and the bag."""
        detail = {'efficiency': f' torque x{self.scale:g}', 'dead': '', 'stuck': '',
                  'propeller': f' thrust x{self.thrust_scale:g} drag x{self.drag_scale:g}'}
        return f'motor {self.motor} {self.kind}{detail[self.kind]}'


def faults_from_list(data: Any, key: str = KEY) -> tuple[MotorFault, ...]:
    """Parse the ``realism.faults`` list (None: no faults)."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise RealismConfigError(f'{key} = {data!r}: must be a list of fault mappings')
    return tuple(MotorFault.from_mapping(item, f'{key}[{i}]') for i, item in enumerate(data))


@dataclass(frozen=True)
class FaultScales:
    """Per-rotor factors in force at one physics step (all ones and no stuck: healthy)."""

    torque: np.ndarray
    thrust: np.ndarray
    drag: np.ndarray
    stuck: np.ndarray

    @property
    def healthy(self) -> bool:
        """Whether no fault is active."""
        return bool(np.all(self.torque == 1.0) and np.all(self.thrust == 1.0)
                    and np.all(self.drag == 1.0) and not np.any(self.stuck))


@dataclass(frozen=True)
class FaultEvent:
    """A fault starting or ending: what the node reports in the bag and /diagnostics."""

    step: int
    time_ns: int
    edge: str
    index: int
    fault: MotorFault

    @property
    def message(self) -> str:
        """One line: 'fault 0 start at t=5.000 s: motor 2 efficiency torque x0.8'."""
        return (f'fault {self.index} {self.edge} at t={self.time_ns * 1e-9:.3f} s: '
                f'{self.fault.description}')


class FaultSchedule:
    """The faults of one vehicle in whole physics steps, and the stuck voltages they hold."""

    def __init__(self, faults: Sequence[MotorFault], physics_step: float) -> None:
        self.faults = tuple(faults)
        self.physics_step = physics_step
        self._windows = []
        for i, fault in enumerate(self.faults):
            key = fault.key if fault.key != KEY else f'{KEY}[{i}]'
            start = whole_steps(f'{key}.start', fault.start, physics_step)
            end = (math.inf if fault.end == math.inf
                   else whole_steps(f'{key}.end', fault.end, physics_step))
            self._windows.append((start, end))
        self._stuck_voltage = np.full(4, math.nan)
        events = []
        for i, ((start, end), fault) in enumerate(zip(self._windows, self.faults)):
            events.append(FaultEvent(start, self._ns(start), 'start', i, fault))
            if end != math.inf:
                events.append(FaultEvent(int(end), self._ns(int(end)), 'end', i, fault))
        self.events = tuple(sorted(events, key=lambda e: (e.step, e.edge != 'end', e.index)))

    def _ns(self, step: int) -> int:
        return round(step * self.physics_step * 1e9)

    def step_at(self, time: float) -> int:
        """Physics step in force at simulated ``time`` [s] (the last step started by then)."""
        return math.floor(time / self.physics_step + 1e-9)

    def active_at(self, time: float) -> list[MotorFault]:
        """Faults in force at simulated ``time`` [s] (see :meth:`active`)."""
        return self.active(self.step_at(time))

    def scales_at(self, time: float) -> 'FaultScales':
        """Scales in force at simulated ``time`` [s] (see :meth:`scales`)."""
        return self.scales(self.step_at(time))

    def active(self, step: int) -> list[MotorFault]:
        """Faults in force at physics step ``step``."""
        return [f for f, (a, b) in zip(self.faults, self._windows) if a <= step < b]

    def scales(self, step: int) -> FaultScales:
        """Per-rotor torque, thrust and drag factors and the stuck mask at ``step``."""
        torque, thrust, drag = np.ones(4), np.ones(4), np.ones(4)
        stuck = np.zeros(4, dtype=bool)
        for fault in self.active(step):
            k = fault.motor - 1
            if fault.kind == 'efficiency':
                torque[k] *= fault.scale
            elif fault.kind == 'dead':
                torque[k] = 0.0
            elif fault.kind == 'stuck':
                stuck[k] = True
            else:
                thrust[k] *= fault.thrust_scale
                drag[k] *= fault.drag_scale
        return FaultScales(torque, thrust, drag, stuck)

    def applied_voltages(self, step: int, voltages: Sequence[float]) -> np.ndarray:
        """
        Voltages the motors get at ``step`` given the plant's held ``voltages`` (4,).

        A stuck motor keeps the voltage of the first step of its fault; call this once per
        physics step, in step order (it remembers that voltage).
        """
        u = np.array(voltages, dtype=float)
        stuck = self.scales(step).stuck
        self._stuck_voltage = np.where(stuck & np.isnan(self._stuck_voltage), u,
                                       np.where(stuck, self._stuck_voltage, math.nan))
        return np.where(stuck, self._stuck_voltage, u)

    def events_between(self, after_step: int, up_to_step: int) -> list[FaultEvent]:
        """Events with ``after_step < step <= up_to_step`` (what one advance crossed)."""
        return [e for e in self.events if after_step < e.step <= up_to_step]


def batched_scales(schedules: Sequence[FaultSchedule], step: int) -> FaultScales:
    """Scales of n vehicles at ``step`` stacked on a leading vehicle axis: (n, 4) each."""
    rows = [schedule.scales(step) for schedule in schedules]
    return FaultScales(np.stack([r.torque for r in rows]), np.stack([r.thrust for r in rows]),
                       np.stack([r.drag for r in rows]), np.stack([r.stuck for r in rows]))


def rotor_wrench(arm: float, b: float, d: float, speeds: Any,
                 thrust_scale: Any = 1.0, drag_scale: Any = 1.0) -> np.ndarray:
    """
    Steady (thrust, tau_x, tau_y, tau_z) of four rotors with per-rotor coefficient scales.

    ``T_i = s_T,i b w_i^2``, ``Q_i = s_Q,i d w_i^2``; ``tau_x = l (T4 - T2)``,
    ``tau_y = l (T3 - T1)``, ``tau_z = Q2 + Q4 - Q1 - Q3`` (docs/PHYSICS.md, "+" layout).
    Shapes broadcast: speeds (..., 4) -> (..., 4) wrench.
    """
    w2 = np.asarray(speeds, dtype=float) ** 2
    thrust = np.asarray(thrust_scale, dtype=float) * b * w2
    torque = np.asarray(drag_scale, dtype=float) * d * w2
    return np.stack([thrust.sum(axis=-1),
                     arm * (thrust[..., 3] - thrust[..., 1]),
                     arm * (thrust[..., 2] - thrust[..., 0]),
                     torque[..., 1] + torque[..., 3] - torque[..., 0] - torque[..., 2]],
                    axis=-1)
