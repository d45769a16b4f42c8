"""Figure of the fuzzy control surfaces u(e, e_dot), one panel per axis (headless)."""

from __future__ import annotations

import os
from typing import Mapping

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from quad_control.fuzzy import FuzzySystem


def write_surface_figure(systems: Mapping[str, FuzzySystem], path: str,
                         points: int = 121) -> str:
    """Write a PNG of each system's control surface; return its path."""
    figure = Figure(figsize=(12, 3.8), constrained_layout=True)
    FigureCanvasAgg(figure)
    for index, (axis, system) in enumerate(systems.items()):
        (e_lo, e_hi), (d_lo, d_hi) = system.input_ranges
        es = [e_lo + (e_hi - e_lo) * i / (points - 1) for i in range(points)]
        ds = [d_lo + (d_hi - d_lo) * i / (points - 1) for i in range(points)]
        surface = system.surface(es, ds)
        ax = figure.add_subplot(1, len(systems), index + 1)
        image = ax.pcolormesh(es, ds, surface, shading='auto', cmap='coolwarm')
        ax.contour(es, ds, surface, levels=9, colors='k', linewidths=0.4)
        unit = 'N m' if axis == 'yaw' else 'N'
        figure.colorbar(image, ax=ax, label=f'U [{unit}]')
        ax.set_xlabel('e [rad]')
        ax.set_ylabel('e_dot [rad/s]')
        ax.set_title(f'{axis}: {"U3" if axis == "yaw" else "U1/U2"}(e, e_dot)')
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    figure.savefig(path, dpi=110)
    return path
