"""
Headless matplotlib figures of one or several recordings (angles in degrees on the plots).

Uses ``matplotlib.figure.Figure`` with the Agg canvas directly: no pyplot, no global backend,
no display needed. Every function takes ``runs`` = ``[(label, BagSeries), ...]`` (several runs
are overlaid, e.g. Lyapunov vs fuzzy-Lyapunov on one scenario), writes a PNG and returns its
path, or None when the runs hold none of the needed topics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from quad_msgs_util.analysis.bag_series import AXES, BagSeries, ROTORS, Series

Runs = Sequence[tuple[str, BagSeries]]
DEG = 180.0 / np.pi
COLORS = ('C0', 'C1', 'C2', 'C3', 'C4', 'C5')


def reference_series(bag: BagSeries) -> Series | None:
    """Return the reference to compare against: attitude_reference, setpoint or trajectory."""
    for key in ('attitude_reference', 'attitude_setpoint', 'attitude_trajectory'):
        s = bag.get(key)
        if s is not None and len(s):
            return s
    return None


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def _ref_kwargs(ref: Series) -> dict[str, str]:
    return {'drawstyle': 'steps-post'} if ref.msgtype.endswith('Vector3Stamped') else {}


def attitude_figure(runs: Runs, path: Path, axes: Sequence[str] = AXES,
                    title: str = 'Attitude vs reference') -> Path | None:
    """Plot attitude (solid) and reference (dashed) per axis in degrees, like Figs. 2 and 3."""
    if not any(b.get('attitude') is not None for _, b in runs):
        return None
    fig = Figure(figsize=(8.0, 2.4 * len(axes) + 0.6))
    subs = fig.subplots(len(axes), 1, sharex=True, squeeze=False)[:, 0]
    for k, (label, bag) in enumerate(runs):
        att = bag.get('attitude')
        ref = reference_series(bag)
        color = COLORS[k % len(COLORS)]
        for ax, name in zip(subs, axes):
            j = AXES.index(name)
            if ref is not None:
                ax.plot(ref.t - bag.t0, ref['value'][:, j] * DEG, '--', color='k' if k == 0
                        else color, lw=1.0, alpha=0.8,
                        label='reference' if len(runs) == 1 else f'reference {label}',
                        **_ref_kwargs(ref))
            if att is not None:
                ax.plot(att.t - bag.t0, att['value'][:, j] * DEG, color=color, lw=1.4,
                        label=label)
            ax.set_ylabel(f'{name} [deg]')
            ax.grid(True, alpha=0.3)
    subs[0].legend(loc='best', fontsize=8)
    subs[0].set_title(title)
    subs[-1].set_xlabel('time [s]')
    return _save(fig, path)


def effort_figure(runs: Runs, path: Path) -> Path | None:
    """Plot collective thrust [N] and body torques [N m] from control_effort."""
    if not any(b.get('control_effort') is not None for _, b in runs):
        return None
    fig = Figure(figsize=(8.0, 8.0))
    subs = fig.subplots(4, 1, sharex=True)
    names = ('thrust [N]', 'tau_x [N m]', 'tau_y [N m]', 'tau_z [N m]')
    for k, (label, bag) in enumerate(runs):
        s = bag.get('control_effort')
        if s is None:
            continue
        cols = [s['force'][:, 2], *s['torque'].T]
        for ax, col in zip(subs, cols):
            ax.plot(s.t - bag.t0, col, color=COLORS[k % len(COLORS)], lw=1.0, label=label)
    for ax, name in zip(subs, names):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    subs[0].legend(loc='best', fontsize=8)
    subs[0].set_title('Control effort')
    subs[-1].set_xlabel('time [s]')
    return _save(fig, path)


def rotor_figure(runs: Runs, path: Path) -> Path | None:
    """Plot rotor speeds [rad/s] and applied voltages [V] (rotor_speeds, motor_command)."""
    if not any(b.get('rotor_speeds') is not None or b.get('motor_command') is not None
               for _, b in runs):
        return None
    fig = Figure(figsize=(8.0, 6.0))
    ax_w, ax_v = fig.subplots(2, 1, sharex=True)
    styles = ('-', '--', ':', '-.')
    volt_label = 'voltage [V]'
    for k, (label, bag) in enumerate(runs):
        color = COLORS[k % len(COLORS)]
        rs = bag.get('rotor_speeds')
        mc = bag.get('motor_command')
        for j, rotor in enumerate(ROTORS):
            tag = f'{label} {rotor}' if len(runs) > 1 else rotor
            if rs is not None:
                ax_w.plot(rs.t - bag.t0, rs['velocity'][:, j], styles[j], color=color, lw=1.0,
                          label=tag)
            volts = rs if rs is not None else mc
            if volts is not None:
                volt_label = ('applied voltage [V]' if volts is rs
                              else 'commanded voltage [V]')
                ax_v.plot(volts.t - bag.t0, volts['effort'][:, j], styles[j], color=color,
                          lw=1.0, label=tag)
    ax_w.set_ylabel('rotor speed [rad/s]')
    ax_v.set_ylabel(volt_label)
    for ax in (ax_w, ax_v):
        ax.grid(True, alpha=0.3)
    ax_w.legend(loc='best', fontsize=7, ncol=2)
    ax_w.set_title('Rotors')
    ax_v.set_xlabel('time [s]')
    return _save(fig, path)


def lyapunov_figure(runs: Runs, path: Path, axes: Sequence[str] = AXES) -> Path | None:
    """Plot V (left) and dV/dt (right) per axis."""
    if not any(b.get('lyapunov') is not None or b.get('lyapunov_rate') is not None
               for _, b in runs):
        return None
    fig = Figure(figsize=(10.0, 2.3 * len(axes) + 0.6))
    subs = fig.subplots(len(axes), 2, sharex=True, squeeze=False)
    for k, (label, bag) in enumerate(runs):
        color = COLORS[k % len(COLORS)]
        for col, key in enumerate(('lyapunov', 'lyapunov_rate')):
            s = bag.get(key)
            if s is None:
                continue
            for i, name in enumerate(axes):
                j = AXES.index(name)
                subs[i, col].plot(s.t - bag.t0, s['value'][:, j], color=color, lw=1.0,
                                  label=label)
    for i, name in enumerate(axes):
        subs[i, 0].set_ylabel(f'V {name}')
        subs[i, 1].set_ylabel(f'dV/dt {name}')
        subs[i, 1].axhline(0.0, color='k', lw=0.6)
        for c in (0, 1):
            subs[i, c].grid(True, alpha=0.3)
    subs[0, 0].set_title('Lyapunov function V')
    subs[0, 1].set_title('dV/dt')
    subs[0, 0].legend(loc='best', fontsize=8)
    subs[-1, 0].set_xlabel('time [s]')
    subs[-1, 1].set_xlabel('time [s]')
    return _save(fig, path)


def write_figures(
    runs: Runs,
    outdir: Path,
    *,
    step_axes: Sequence[str] = (),
    tracking_axes: Sequence[str] = (),
) -> dict[str, Path]:
    """
    Write all figures into ``outdir``; return ``{name: path}`` of those written.

    ``step_axes`` get a Fig. 2 style plot each (``step_<axis>.png``), ``tracking_axes`` one
    Fig. 3 style plot together (``tracking.png``).
    """
    outdir = Path(outdir)
    made: dict[str, Path | None] = {
        'attitude': attitude_figure(runs, outdir / 'attitude.png'),
        'control_effort': effort_figure(runs, outdir / 'control_effort.png'),
        'rotors': rotor_figure(runs, outdir / 'rotors.png'),
        'lyapunov': lyapunov_figure(runs, outdir / 'lyapunov.png'),
    }
    for axis in step_axes:
        made[f'step_{axis}'] = attitude_figure(runs, outdir / f'step_{axis}.png', [axis],
                                               f'{axis.capitalize()} step response')
    if tracking_axes:
        made['tracking'] = attitude_figure(runs, outdir / 'tracking.png', list(tracking_axes),
                                           'Tracking: ' + ' & '.join(tracking_axes))
    return {k: v for k, v in made.items() if v is not None}


def comparison_attitude_figure(runs: Runs, path: Path, axes: Sequence[str] = AXES,
                               title: str = 'Attitude per law') -> Path | None:
    """
    Overlay the attitude of every run on one set of axes per axis, the reference once.

    The runs of a comparison fly one scenario, so they share the reference: it is drawn
    from the first run that has one (dashed, black).
    """
    if not any(b.get('attitude') is not None for _, b in runs):
        return None
    fig = Figure(figsize=(8.0, 2.4 * len(axes) + 0.6))
    subs = fig.subplots(len(axes), 1, sharex=True, squeeze=False)[:, 0]
    ref_drawn = False
    for k, (label, bag) in enumerate(runs):
        ref = reference_series(bag)
        att = bag.get('attitude')
        for ax, name in zip(subs, axes):
            j = AXES.index(name)
            if ref is not None and not ref_drawn:
                ax.plot(ref.t - bag.t0, ref['value'][:, j] * DEG, '--', color='k', lw=1.0,
                        label='reference', **_ref_kwargs(ref))
            if att is not None:
                ax.plot(att.t - bag.t0, att['value'][:, j] * DEG,
                        color=COLORS[k % len(COLORS)], lw=1.2, label=label)
            ax.set_ylabel(f'{name} [deg]')
            ax.grid(True, alpha=0.3)
        ref_drawn = ref_drawn or ref is not None
    subs[0].legend(loc='best', fontsize=8)
    subs[0].set_title(title)
    subs[-1].set_xlabel('time [s]')
    return _save(fig, path)


def comparison_torque_figure(runs: Runs, path: Path,
                             title: str = 'Body torques per law') -> Path | None:
    """Overlay the body torques (control_effort) of every run, one panel per axis."""
    if not any(b.get('control_effort') is not None for _, b in runs):
        return None
    fig = Figure(figsize=(8.0, 6.6))
    subs = fig.subplots(3, 1, sharex=True)
    for k, (label, bag) in enumerate(runs):
        s = bag.get('control_effort')
        if s is None:
            continue
        for ax, col in zip(subs, s['torque'].T):
            ax.plot(s.t - bag.t0, col, color=COLORS[k % len(COLORS)], lw=0.8, label=label,
                    alpha=0.85)
    for ax, name in zip(subs, ('tau_x [N m]', 'tau_y [N m]', 'tau_z [N m]')):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    subs[0].legend(loc='best', fontsize=8)
    subs[0].set_title(title)
    subs[-1].set_xlabel('time [s]')
    return _save(fig, path)


def comparison_figures(runs: Runs, outdir: Path, *, axes: Sequence[str] = AXES,
                       title: str = 'Attitude per law') -> dict[str, Path]:
    """Write compare_attitude.png and compare_torque.png; return those written by name."""
    outdir = Path(outdir)
    made = {'compare_attitude': comparison_attitude_figure(runs, outdir / 'compare_attitude.png',
                                                           axes, title),
            'compare_torque': comparison_torque_figure(runs, outdir / 'compare_torque.png')}
    return {k: v for k, v in made.items() if v is not None}
