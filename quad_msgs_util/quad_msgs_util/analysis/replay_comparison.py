"""
Compare a controller's motor commands with recorded ones, step by step (the ``replay`` tool).

A replay feeds a bag's recorded imu stream into a live controller and collects its answers;
this module says how those answers differ from the commands recorded in the bag. It knows
nothing of ROS: commands are (stamp, rotor velocities, rotor efforts), aligned by stamp (the
controller stamps each command like the imu it answers).

* **Identical** means bit for bit: every recorded step answered, every velocity and effort the
  same IEEE double (a NaN equals a NaN of the same bits), which is what our own stack gives
  for a bag it recorded in lockstep (the controller is deterministic given its inputs).
* Otherwise the report gives, per rotor, the max and RMS of |replayed - recorded| for the
  velocities [rad/s] and the efforts [V], the first divergent step (its index in the recorded
  stream, stamp, field, rotor, both values), the steps missing from the replay and the
  answers the recording does not have.
* ``tolerance`` [same units as the values] decides the verdict: exceeded when a difference is
  larger, or a recorded step has no answer. Tolerance 0 asks for equal values (a regression
  test "the law did not change"); a step that differs by 0.0 with different bits (0.0 and
  -0.0) is not identical but within tolerance 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Optional, Sequence

import numpy as np

FIELDS = ('velocity', 'effort')
UNITS = {'velocity': 'rad/s', 'effort': 'V'}
MAX_LISTED = 10  # stamps listed in the report's missing/extra lists


@dataclass(frozen=True)
class Command:
    """One motor command: its stamp and the per-rotor velocity and effort, in rotor order."""

    stamp_ns: int
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


@dataclass
class FieldDifference:
    """Per-rotor max and RMS of |replayed - recorded| of one field over the compared steps."""

    max_abs: list[float]
    rms: list[float]

    def as_dict(self, rotors: Sequence[str]) -> dict[str, Any]:
        """Return ``{rotor: {max_abs, rms}}`` (JSON)."""
        return {rotor: {'max_abs': _number(m), 'rms': _number(r)}
                for rotor, m, r in zip(rotors, self.max_abs, self.rms)}


@dataclass
class Divergence:
    """Where replay and recording first differ."""

    step: int  # index in the recorded command stream
    stamp_ns: int
    field: str  # velocity, effort, or 'missing' (no answer)
    rotor: str
    recorded: float
    replayed: float

    def as_dict(self) -> dict[str, Any]:
        """Return the divergence as JSON values."""
        return {'step': self.step, 'stamp_s': self.stamp_ns * 1e-9, 'field': self.field,
                'rotor': self.rotor, 'recorded': _number(self.recorded),
                'replayed': _number(self.replayed),
                'difference': _number(abs(self.replayed - self.recorded))}


@dataclass
class ReplayReport:
    """The step-by-step comparison of a replay with its recording."""

    rotors: tuple[str, ...]
    tolerance: float
    recorded_steps: int
    compared_steps: int
    identical_steps: int
    missing: list[int]  # recorded stamps without an answer
    extra: list[int]  # answered stamps the recording does not hold
    duplicates: int  # repeated stamps (first of each kept), both sides
    differences: dict[str, FieldDifference]
    first_divergence: Optional[Divergence]
    first_exceeding: Optional[Divergence]
    #: per compared step: stamp [ns] and |difference| per rotor of each field (figures)
    stamps_ns: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, np.int64))
    step_differences: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    @property
    def identical(self) -> bool:
        """Return whether every recorded step was answered bit for bit, with nothing extra."""
        return (self.recorded_steps > 0 and not self.missing and not self.extra
                and self.identical_steps == self.recorded_steps)

    @property
    def exceeded(self) -> bool:
        """Return whether a difference is above the tolerance or a recorded step is missing."""
        return self.first_exceeding is not None

    def max_abs(self, name: str) -> tuple[float, str]:
        """Return the largest |difference| of field ``name`` and its rotor."""
        values = self.differences[name].max_abs
        if not values:
            return 0.0, ''
        k = int(np.argmax(np.nan_to_num(values, nan=math.inf)))
        return values[k], self.rotors[k]

    def as_dict(self) -> dict[str, Any]:
        """Return the report as JSON values."""
        return {
            'identical': self.identical,
            'tolerance': self.tolerance,
            'tolerance_exceeded': self.exceeded,
            'recorded_steps': self.recorded_steps,
            'compared_steps': self.compared_steps,
            'identical_steps': self.identical_steps,
            'missing_steps': len(self.missing),
            'first_missing_stamps_s': [t * 1e-9 for t in self.missing[:MAX_LISTED]],
            'extra_steps': len(self.extra),
            'first_extra_stamps_s': [t * 1e-9 for t in self.extra[:MAX_LISTED]],
            'duplicate_stamps': self.duplicates,
            'units': dict(UNITS),
            'difference': {name: diff.as_dict(self.rotors)
                           for name, diff in self.differences.items()},
            'first_divergence': (self.first_divergence.as_dict()
                                 if self.first_divergence else None),
            'first_exceeding': self.first_exceeding.as_dict() if self.first_exceeding else None,
        }

    def summary(self) -> str:
        """Return the one-line verdict."""
        if self.identical:
            return (f'identical: {self.recorded_steps} steps, every velocity and effort bit for '
                    'bit')
        parts = [f'{self.compared_steps} of {self.recorded_steps} steps compared, '
                 f'{self.compared_steps - self.identical_steps} differ']
        if self.first_divergence is not None:
            d = self.first_divergence
            parts.append(f'first at step {d.step} (t={d.stamp_ns * 1e-9:.3f} s, {d.field} '
                         f'{d.rotor})')
        for name in FIELDS:
            value, rotor = self.max_abs(name)
            if rotor and value != 0.0:
                parts.append(f'max |d {name}| {value:.3g} {UNITS[name]} ({rotor})')
        if self.missing:
            parts.append(f'{len(self.missing)} recorded steps not answered')
        if self.extra:
            parts.append(f'{len(self.extra)} answers not in the recording')
        verdict = 'exceeded' if self.exceeded else 'within'
        return '; '.join(parts) + f'; {verdict} tolerance {self.tolerance:g}'


def _number(value: float) -> Optional[float]:
    """Return a JSON-safe number (None for NaN and infinities)."""
    return float(value) if math.isfinite(value) else None


def _first_by_stamp(commands: Sequence[Command]) -> tuple[dict[int, Command], int]:
    """Return {stamp: first command with that stamp} and the count of repeated stamps."""
    by_stamp: dict[int, Command] = {}
    repeated = 0
    for command in commands:
        if command.stamp_ns in by_stamp:
            repeated += 1
        else:
            by_stamp[command.stamp_ns] = command
    return by_stamp, repeated


def _array(commands: Sequence[Command], name: str, rotors: int) -> np.ndarray:
    """Return the ``name`` values of ``commands`` as an (n, rotors) float64 array."""
    out = np.full((len(commands), rotors), np.nan)
    for row, command in enumerate(commands):
        values = getattr(command, name)[:rotors]
        out[row, :len(values)] = values
    return out


def compare_commands(recorded: Sequence[Command], replayed: Sequence[Command],
                     rotors: Sequence[str], tolerance: float = 0.0) -> ReplayReport:
    """
    Align ``replayed`` with ``recorded`` by stamp and report the differences.

    Steps are the recorded commands in stamp order (the first of a repeated stamp); an
    answer for a stamp the recording does not hold is counted as extra, not compared.
    """
    if not math.isfinite(tolerance) or tolerance < 0.0:
        raise ValueError(f'tolerance {tolerance!r}: must be a finite number >= 0')
    rotors = tuple(rotors)
    n_rotors = len(rotors)
    wanted, repeated_recorded = _first_by_stamp(recorded)
    answers, repeated_replayed = _first_by_stamp(replayed)
    steps = sorted(wanted)
    missing = [t for t in steps if t not in answers]
    extra = sorted(t for t in answers if t not in wanted)
    compared = [t for t in steps if t in answers]
    index = {t: k for k, t in enumerate(steps)}
    mine = [wanted[t] for t in compared]
    theirs = [answers[t] for t in compared]
    differences: dict[str, FieldDifference] = {}
    per_step: dict[str, np.ndarray] = {}
    same = np.ones(len(compared), dtype=bool)
    first: Optional[Divergence] = None
    exceeding: Optional[Divergence] = None
    candidates: list[tuple[int, Divergence, bool]] = []
    for name in FIELDS:
        a, b = _array(mine, name, n_rotors), _array(theirs, name, n_rotors)
        bitwise = a.view(np.uint64) == b.view(np.uint64)
        same &= bitwise.all(axis=1)
        diff = np.abs(b - a)
        diff[bitwise] = 0.0
        diff[np.isnan(diff)] = math.inf  # NaN against a number (or different NaNs)
        per_step[name] = diff
        if len(compared):
            differences[name] = FieldDifference(
                diff.max(axis=0).tolist(), np.sqrt(np.mean(diff ** 2, axis=0)).tolist())
        else:
            differences[name] = FieldDifference([math.nan] * n_rotors, [math.nan] * n_rotors)
        for rows, is_exceeding in ((~bitwise, False), (diff > tolerance, True)):
            hits = np.argwhere(rows)
            if len(hits):
                row, col = (int(v) for v in hits[0])
                t = compared[row]
                candidates.append((index[t], Divergence(index[t], t, name, rotors[col],
                                                        float(a[row, col]),
                                                        float(b[row, col])), is_exceeding))
    if missing:
        t = missing[0]
        gap = Divergence(index[t], t, 'missing', '', math.nan, math.nan)
        candidates += [(index[t], gap, False), (index[t], gap, True)]
    for step, divergence, is_exceeding in sorted(candidates, key=lambda c: c[0]):
        if is_exceeding and exceeding is None:
            exceeding = divergence
        if not is_exceeding and first is None:
            first = divergence
    return ReplayReport(rotors, tolerance, len(steps), len(compared), int(same.sum()), missing,
                        extra, repeated_recorded + repeated_replayed, differences, first,
                        exceeding, np.asarray(compared, dtype=np.int64), per_step)


@dataclass
class ReferenceCheck:
    """
    The reference the controller tracked in the replay against the recorded one, by stamp.

    The reference depends only on the inputs (setpoints, trajectories) and the stamps, not on
    the law or its gains: where it differs, the replay did not feed the controller what the
    recording did (an input taken late or lost), and a command difference there says nothing
    about the law.
    """

    compared: int
    differing: int
    first_step: Optional[int]  # index among the recorded steps
    first_stamp_ns: Optional[int]

    def as_dict(self) -> dict[str, Any]:
        """Return the check as JSON values."""
        return {'compared_steps': self.compared, 'differing_steps': self.differing,
                'first_differing_step': self.first_step,
                'first_differing_stamp_s': (None if self.first_stamp_ns is None
                                            else self.first_stamp_ns * 1e-9)}

    def summary(self) -> str:
        """Return a clause for the summary line ('' when the references agree)."""
        if not self.differing:
            return ''
        return (f'the reference differs from the recorded one at {self.differing} steps from '
                f'step {self.first_step}: the inputs were not replayed as recorded')


def compare_references(recorded: dict[int, tuple[float, ...]],
                       replayed: dict[int, tuple[float, ...]]) -> ReferenceCheck:
    """Compare the references (roll, pitch, yaw by stamp) at the stamps both hold, exactly."""
    steps = sorted(recorded)
    differing = [k for k, t in enumerate(steps)
                 if t in replayed and tuple(replayed[t]) != tuple(recorded[t])]
    compared = sum(t in replayed for t in steps)
    first = differing[0] if differing else None
    return ReferenceCheck(compared, len(differing), first,
                          steps[first] if first is not None else None)


def write_difference_figure(report: ReplayReport, path: str, title: str = '') -> None:
    """Plot |replayed - recorded| per step and rotor (velocity and effort) to ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, 6), constrained_layout=True)
    FigureCanvasAgg(figure)
    axes = figure.subplots(len(FIELDS), 1, sharex=True)
    t = report.stamps_ns * 1e-9
    for ax, name in zip(axes, FIELDS):
        diff = report.step_differences.get(name, np.zeros((0, len(report.rotors))))
        for k, rotor in enumerate(report.rotors):
            if len(t):
                ax.plot(t, np.minimum(diff[:, k], np.finfo(float).max), label=rotor,
                        linewidth=0.8)
        ax.set_ylabel(f'|d {name}| [{UNITS[name]}]')
        ax.grid(True, alpha=0.3)
        if report.tolerance > 0:
            ax.axhline(report.tolerance, color='k', linestyle='--', linewidth=0.8,
                       label='tolerance')
        ax.legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('stamp [s]')
    figure.suptitle(title or 'replay: controller answers against the recording')
    figure.savefig(path)
