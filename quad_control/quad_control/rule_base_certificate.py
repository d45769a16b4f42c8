"""
Lyapunov check of a fuzzy rule base on the paper's partial model (the core of ``certify``).

The paper designs its rule base so that V = (e^2 + e_dot^2) / 2 decreases under its partial
model of each axis, e'' = c U (Eqs. 8-9), with c the plant gain the vehicle gives U:

    roll  c = l / Ixx,   pitch c = l / Iyy,   yaw c = -1 / Izz   (tau_z = -U3)
    dV/dt = e_dot (e + c U(e, e_dot))

This module evaluates dV/dt on a grid of (e, e_dot) that covers the input universes and a
band beyond them (where the engine clips the inputs), refines every grid cell whose corners
disagree in sign, and reports:

* where dV/dt > 0 inside the universes (area fraction, largest value, where), and separately
  outside them;
* the set dV/dt = 0 and LaSalle's question: it always contains the line e_dot = 0; a
  trajectory stays in it only at points where U(e, 0) = 0 (equilibria of the partial model,
  reported as e-intervals), or on a circle e^2 + e_dot^2 = r^2 (the partial model's orbits
  where e + c U = 0) lying entirely in the set (reported radii);
* the range of plant gain c for which dV/dt <= 0 holds at every evaluated point of the
  universes: dV/dt is affine in c, so each point bounds c from one side
  (e_dot U > 0: c <= -e / U; e_dot U < 0: c >= -e / U; e_dot U = 0 needs e e_dot <= 0);
  and whether the vehicle's c lies in it, with the margin.

A grid is evidence, not proof: the report states the grid, the refinement and the number of
evaluations. The corners of a cell do not bound its inside (the centroid of clipped Gaussian,
Z and S sets is not monotone in the clip levels), so, for a FuzzySystem, :func:`bound_cells`
adds a proof on cells: it encloses U on each cell soundly (:mod:`quad_control.fuzzy.
interval_bounds`: exact membership and rule-strength ranges for every membership kind, the
Karnik-Mendel centroid range between the lower and upper aggregates, the no-rule default) and
certifies the sign of g = e + c U on cells where e_dot has one sign (split at e_dot = 0; on
the line itself dV/dt = 0): dV/dt <= 0 on a cell with e_dot >= 0 iff g <= 0 there, so the
line e_dot = 0 is certifiable. Undecided cells are bisected up to a depth; the report gives
the area certified, violated (dV/dt > 0 on the whole cell off e_dot = 0) and undecided,
inside and outside the universes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Mapping, Optional, Protocol, Sequence

import numpy as np
from quad_control.fuzzy.interval_bounds import SystemBounds
from quad_msgs_util.vehicle_parameters import VehicleParameters

AXES = ('roll', 'pitch', 'yaw')
#: Probe rows at e_dot = +-PROBE x (width of the e_dot universe).
PROBE = 1e-9
#: A bound on c beyond UNBOUNDED x |c| comes from the probe rows: it grows without limit.
UNBOUNDED = 1e6


class RuleBase(Protocol):
    """What the check needs of a fuzzy system: two inputs (e, e_dot) and ``evaluate``."""

    input_ranges: tuple[tuple[float, float], ...]

    def evaluate(self, *inputs: float) -> float:
        """Crisp output U for crisp inputs (clipped to the universes by the system)."""


def plant_gains(vehicle: VehicleParameters) -> dict[str, float]:
    """Return the partial model's c per axis: e'' = c U (roll, pitch l/I, yaw -1/Izz)."""
    arm = vehicle.arm_length
    return {'roll': arm / vehicle.inertia_xx, 'pitch': arm / vehicle.inertia_yy,
            'yaw': -1.0 / vehicle.inertia_zz}


@dataclass
class RegionFindings:
    """dV/dt > 0 findings in one region (inside or outside the universes)."""

    points: int = 0
    positive_points: int = 0
    positive_area_fraction: float = 0.0
    max_positive: float = 0.0
    max_positive_at: Optional[tuple[float, float]] = None
    #: per quadrant of (sign e, sign e_dot): bounding box (e_lo, e_hi, d_lo, d_hi) of positives
    boxes: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Return the findings as JSON-ready data."""
        return {'points': self.points, 'positive_points': self.positive_points,
                'positive_area_fraction': self.positive_area_fraction,
                'max_positive_rate': self.max_positive,
                'max_positive_at': list(self.max_positive_at) if self.max_positive_at else None,
                'positive_boxes': {k: list(v) for k, v in self.boxes.items()}}


@dataclass
class AxisCertificate:
    """Everything the check found for one axis."""

    axis: str
    plant_gain: float
    universe: tuple[tuple[float, float], tuple[float, float]]
    region: tuple[tuple[float, float], tuple[float, float]]
    grid: tuple[int, int]
    refinement: int
    refined_cells: int
    evaluations: int
    inside: RegionFindings
    outside: RegionFindings
    equilibria: list[tuple[float, float]]
    orbit_radii: list[float]
    gain_range: Optional[tuple[float, float]]
    gain_range_blocked_at: Optional[tuple[float, float]]
    e_values: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    rate_values: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    dv_values: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    #: per-cell proof (None when the rule base is not a FuzzySystem or bounds were not asked)
    bound: Optional['CellCertificate'] = None

    @property
    def decreasing(self) -> bool:
        """dV/dt <= 0 at every evaluated point of the universes, at the vehicle's c."""
        return self.inside.positive_points == 0

    @property
    def asymptotic(self) -> bool:
        """Decreasing, and only the origin is invariant in dV/dt = 0 (LaSalle on the grid)."""
        return self.decreasing and not self.equilibria and not self.orbit_radii

    @property
    def gain_scale(self) -> Optional[tuple[float, float]]:
        """
        Factors k (low, high) by which the vehicle's c may be scaled, dV/dt <= 0 kept.

        The plant's margin: c = l / I, so an inertia 1/k times the vehicle's is still covered.
        None when the vehicle's c is outside the range (or the range is empty).
        """
        if self.gain_range is None:
            return None
        low, high = self.gain_range
        c = self.plant_gain
        if not low <= c <= high:
            return None
        factors = sorted((low / c, high / c))
        return factors[0], factors[1]

    def as_dict(self) -> dict[str, Any]:
        """Return the certificate as JSON-ready data (infinities as None)."""
        def finite(value: float) -> Optional[float]:
            return value if math.isfinite(value) else None
        return {
            'axis': self.axis, 'plant_gain': self.plant_gain,
            'universe': [list(self.universe[0]), list(self.universe[1])],
            'region': [list(self.region[0]), list(self.region[1])],
            'grid': list(self.grid), 'refinement': self.refinement,
            'refined_cells': self.refined_cells, 'evaluations': self.evaluations,
            'inside': self.inside.as_dict(), 'outside': self.outside.as_dict(),
            'decreasing_on_universe': self.decreasing,
            'equilibria_e_intervals': [list(i) for i in self.equilibria],
            'invariant_orbit_radii': self.orbit_radii,
            'asymptotically_stable_on_grid': self.asymptotic,
            'gain_range': (None if self.gain_range is None
                           else [finite(self.gain_range[0]), finite(self.gain_range[1])]),
            'gain_range_blocked_at': (list(self.gain_range_blocked_at)
                                      if self.gain_range_blocked_at else None),
            'gain_scale_factors': (None if self.gain_scale is None
                                   else [finite(k) for k in self.gain_scale]),
            'cell_bounds': self.bound.as_dict() if self.bound is not None else None,
        }


def _axis_grid(lo: float, hi: float, cells: int, beyond: float) -> tuple[np.ndarray, int]:
    """Nodes over [lo, hi] extended by ``beyond`` of its width each side; index of lo."""
    step = (hi - lo) / cells
    extra = int(round(beyond * cells))
    nodes = lo + step * np.arange(-extra, cells + extra + 1)
    nodes[extra] = lo
    nodes[extra + cells] = hi
    return nodes, extra


def _findings(e: np.ndarray, d: np.ndarray, dv: np.ndarray, tolerance: float,
              cell_fraction: float) -> RegionFindings:
    """Summarise the dV/dt > tolerance points among (e, d, dv) (flat arrays)."""
    found = RegionFindings(points=int(e.size))
    positive = dv > tolerance
    found.positive_points = int(positive.sum())
    found.positive_area_fraction = cell_fraction
    if found.positive_points:
        index = int(np.argmax(np.where(positive, dv, -np.inf)))
        found.max_positive = float(dv[index])
        found.max_positive_at = (float(e[index]), float(d[index]))
        for name, mask in (('e>0,e_dot>0', (e > 0) & (d > 0)), ('e<0,e_dot>0', (e < 0) & (d > 0)),
                           ('e<0,e_dot<0', (e < 0) & (d < 0)), ('e>0,e_dot<0', (e > 0) & (d < 0)),
                           ('on an axis', (e == 0) | (d == 0))):
            hit = positive & mask
            if hit.any():
                found.boxes[name] = (float(e[hit].min()), float(e[hit].max()),
                                     float(d[hit].min()), float(d[hit].max()))
    return found


def _intervals(values: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """Maximal runs of consecutive flagged grid values, as (first, last) pairs."""
    runs: list[tuple[float, float]] = []
    start: Optional[float] = None
    previous = 0.0
    for value, flag in zip(values, flags):
        if flag and start is None:
            start = float(value)
        if not flag and start is not None:
            runs.append((start, previous))
            start = None
        previous = float(value)
    if start is not None:
        runs.append((start, previous))
    return runs


def certify_axis(system: RuleBase, plant_gain: float, axis: str = 'roll', cells: int = 120,
                 beyond: float = 0.25, refinement: int = 6, orbit_points: int = 360,
                 bound_depth: Optional[int] = 10, bound_grid: int = 16) -> AxisCertificate:
    """
    Check dV/dt = e_dot (e + c U) for one rule base and plant gain c.

    ``cells`` grid cells span each universe, ``beyond`` of its width is added on each side,
    and every cell whose corners are not all of one sign (-, 0, +) is evaluated again on a
    ``refinement`` x ``refinement`` interior grid. For a FuzzySystem (one with ``rules``),
    :func:`bound_cells` also bounds dV/dt per cell (``bound_grid`` cells per universe,
    bisected ``bound_depth`` times at most; None skips it).
    """
    if len(system.input_ranges) != 2:
        raise ValueError(f'{axis}: a rule base with inputs (e, e_dot) is needed, this one has '
                         f'{len(system.input_ranges)}')
    if not math.isfinite(plant_gain) or plant_gain == 0.0:
        raise ValueError(f'{axis}: plant gain c = {plant_gain}: must be finite and non-zero')
    (e_lo, e_hi), (d_lo, d_hi) = system.input_ranges
    es, e0 = _axis_grid(e_lo, e_hi, cells, beyond)
    ds, d0 = _axis_grid(d_lo, d_hi, cells, beyond)
    evaluate = system.evaluate
    u = np.array([[evaluate(float(e), float(d)) for d in ds] for e in es])
    e_grid, d_grid = np.meshgrid(es, ds, indexing='ij')
    dv = d_grid * (e_grid + plant_gain * u)
    scale = max(abs(es).max() * abs(ds).max(), abs(ds).max() * abs(plant_gain * u).max(), 1e-300)
    tolerance = 1e-12 * scale
    sign = np.where(dv > tolerance, 1, np.where(dv < -tolerance, -1, 0))
    corners = np.stack([sign[:-1, :-1], sign[1:, :-1], sign[:-1, 1:], sign[1:, 1:]])
    mixed = (corners.min(axis=0) != corners.max(axis=0))
    cell_positive = (corners == 1).any(axis=0)
    fine_e: list[float] = []
    fine_d: list[float] = []
    fine_u: list[float] = []
    fractions = (np.arange(refinement) + 0.5) / refinement
    for i, j in zip(*np.nonzero(mixed)):
        for fe in fractions:
            for fd in fractions:
                e = float(es[i] + fe * (es[i + 1] - es[i]))
                d = float(ds[j] + fd * (ds[j + 1] - ds[j]))
                fine_e.append(e)
                fine_d.append(d)
                fine_u.append(evaluate(e, d))
    # Probe rows next to e_dot = 0, where the paper's sets all vanish: U(e, 0+) decides
    # whether any c works (a U that tends to 0 there makes the bound on c grow without limit).
    probe = PROBE * (d_hi - d_lo)
    for e in es[e0:e0 + cells + 1]:
        for d in (-probe, probe):
            fine_e.append(float(e))
            fine_d.append(d)
            fine_u.append(evaluate(float(e), d))
    fe_arr, fd_arr, fu_arr = np.array(fine_e), np.array(fine_d), np.array(fine_u)
    fdv = fd_arr * (fe_arr + plant_gain * fu_arr)
    all_e = np.concatenate([e_grid.ravel(), fe_arr])
    all_d = np.concatenate([d_grid.ravel(), fd_arr])
    all_u = np.concatenate([u.ravel(), fu_arr])
    all_dv = np.concatenate([dv.ravel(), fdv])
    eps = 1e-12 * max(e_hi - e_lo, d_hi - d_lo)
    inside = ((all_e >= e_lo - eps) & (all_e <= e_hi + eps)
              & (all_d >= d_lo - eps) & (all_d <= d_hi + eps))
    inside_cells = np.zeros_like(cell_positive)
    inside_cells[e0:e0 + cells, d0:d0 + cells] = True
    refined = int(mixed.sum()) * refinement * refinement
    if refined:
        per_cell = refinement * refinement
        hot = (fdv[:refined] > tolerance).reshape(-1, per_cell).any(axis=1)
        for (i, j), flag in zip(zip(*np.nonzero(mixed)), hot):
            cell_positive[i, j] |= bool(flag)
    inside_fraction = float(cell_positive[inside_cells].mean())
    outside_cells = ~inside_cells
    outside_fraction = float(cell_positive[outside_cells].mean()) if outside_cells.any() else 0.0
    inside_found = _findings(all_e[inside], all_d[inside], all_dv[inside], tolerance,
                             inside_fraction)
    outside_found = _findings(all_e[~inside], all_d[~inside], all_dv[~inside], tolerance,
                              outside_fraction)
    # LaSalle, part 1: on e_dot = 0 (inside the universe) a trajectory stays iff U(e, 0) = 0.
    on_axis = u[e0:e0 + cells + 1, int(np.argmin(abs(ds)))] if (ds == 0).any() else None
    equilibria: list[tuple[float, float]] = []
    if on_axis is not None:
        accel = abs(plant_gain * on_axis)
        flat = accel <= 1e-12 * max(1.0, abs(plant_gain * u).max())
        flags = flat & (abs(es[e0:e0 + cells + 1]) > 0.5 * (es[1] - es[0]))
        equilibria = _intervals(es[e0:e0 + cells + 1], flags)
    # LaSalle, part 2: orbits of the partial model inside dV/dt = 0: circles on which
    # e + c U = 0 wherever e_dot != 0.
    radius_max = min(abs(e_lo), abs(e_hi), abs(d_lo), abs(d_hi))
    radii = []
    angles = np.linspace(0.0, 2.0 * math.pi, orbit_points, endpoint=False)
    for radius in np.linspace(radius_max / 20.0, radius_max, 20):
        values = [math.sin(a) * radius * (math.cos(a) * radius + plant_gain
                                          * evaluate(math.cos(a) * radius, math.sin(a) * radius))
                  for a in angles]
        if max(abs(v) for v in values) <= tolerance:
            radii.append(float(radius))
    step = (float(es[1] - es[0]), float(ds[1] - ds[0]))
    bound_e, bound_d, bound_u = _refine_bound(
        evaluate, all_e[inside], all_d[inside], all_u[inside], step,
        ((e_lo, e_hi), (d_lo, d_hi)), tolerance)
    gain_range, blocked = _gain_range(bound_e, bound_d, bound_u, tolerance)
    if gain_range is not None and (gain_range[0] > UNBOUNDED * abs(plant_gain)
                                   or gain_range[1] < -UNBOUNDED * abs(plant_gain)):
        gain_range = None          # the bound grows without limit as e_dot -> 0
    bound = None
    if bound_depth is not None and hasattr(system, 'rules'):
        bound = bound_cells(system, plant_gain, cells=bound_grid, beyond=beyond,
                            depth=bound_depth)
    return AxisCertificate(
        bound=bound, axis=axis, plant_gain=plant_gain, universe=((e_lo, e_hi), (d_lo, d_hi)),
        region=((float(es[0]), float(es[-1])), (float(ds[0]), float(ds[-1]))),
        grid=(len(es), len(ds)), refinement=refinement, refined_cells=int(mixed.sum()),
        evaluations=int(u.size + fu_arr.size + 20 * orbit_points), inside=inside_found,
        outside=outside_found, equilibria=equilibria, orbit_radii=radii,
        gain_range=gain_range, gain_range_blocked_at=blocked,
        e_values=es, rate_values=ds, dv_values=dv)


def _refine_bound(evaluate: Callable[[float, float], float], e: np.ndarray, d: np.ndarray,
                  u: np.ndarray, step: tuple[float, float],
                  ranges: tuple[tuple[float, float], tuple[float, float]], tolerance: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Add a fine local grid (one cell around) at the points that bind the c-range."""
    a, b = d * u, d * e
    points = []
    for side, pick in ((a > 0, np.argmin), (a < 0, np.argmax)):  # c <= bound / c >= bound
        if side.any():
            index = np.nonzero(side)[0][int(pick((tolerance - b[side]) / a[side]))]
            points.append((float(e[index]), float(d[index])))
    extra_e, extra_d, extra_u = [], [], []
    (e_lo, e_hi), (d_lo, d_hi) = ranges
    for pe, pd in points:
        for fe in np.linspace(-1.0, 1.0, 21):
            for fd in np.linspace(-1.0, 1.0, 21):
                x = min(max(pe + fe * step[0], e_lo), e_hi)
                y = min(max(pd + fd * step[1], d_lo), d_hi)
                extra_e.append(x)
                extra_d.append(y)
                extra_u.append(evaluate(x, y))
    return (np.concatenate([e, extra_e]), np.concatenate([d, extra_d]),
            np.concatenate([u, extra_u]))


def _gain_range(e: np.ndarray, d: np.ndarray, u: np.ndarray, tolerance: float
                ) -> tuple[Optional[tuple[float, float]], Optional[tuple[float, float]]]:
    """Interval of c with d (e + c u) <= tolerance at every point; None if empty."""
    a = d * u
    b = d * e
    tiny = 1e-15 * max(abs(a).max(initial=0.0), 1e-300)
    free = abs(a) <= tiny
    violating = free & (b > tolerance)
    if violating.any():
        index = int(np.argmax(np.where(violating, b, -np.inf)))
        return None, (float(e[index]), float(d[index]))
    upper = a > tiny
    lower = a < -tiny
    high = float(np.min((tolerance - b[upper]) / a[upper])) if upper.any() else math.inf
    low = float(np.max((tolerance - b[lower]) / a[lower])) if lower.any() else -math.inf
    if low > high:
        return None, None
    return (low, high), None


CERTIFIED, VIOLATED, UNDECIDED = 'certified', 'violated', 'undecided'

#: Where the per-cell bound is exact, and where it is only sound (for the report).
BOUND_NOTE = ('membership ranges over an interval are exact for every supported kind (trapmf, '
              'trimf, gaussmf, zmf, smf: monotone pieces) and rule strengths are exact per '
              'rule; the clip levels and the Karnik-Mendel centroid range between the lower and '
              'upper aggregates (integrated in closed form) make the enclosure of U sound but '
              'loose, loosest where a lower level is 0 (e.g. next to e_dot = 0 for the paper '
              'rule base, whose e_dot sets vanish there); the bound is widened by 1e-9 of the '
              'output width for float rounding (not outward-rounded arithmetic); cells are split '
              'at e_dot = 0 and certified on the sign of e + c U (dV/dt = 0 on that line)')


@dataclass
class CellCertificate:
    """Per-cell sign bounds of dV/dt for one axis (a proof on the cells it certifies)."""

    grid: tuple[int, int]
    max_depth: int
    cells: list[tuple[float, float, float, float, str]]
    #: area fractions per status, inside and outside the universes
    inside: dict[str, float]
    outside: dict[str, float]
    depth_reached: int
    budget_exhausted: bool

    @property
    def proven_decreasing(self) -> bool:
        """dV/dt <= 0 on every cell of the universes (a proof, up to float rounding)."""
        return self.inside[CERTIFIED] == 1.0

    def as_dict(self) -> dict[str, Any]:
        """Return the cell certificate as JSON-ready data (cell list left out)."""
        return {'initial_grid': list(self.grid), 'max_depth': self.max_depth,
                'depth_reached': self.depth_reached, 'cells': len(self.cells),
                'budget_exhausted': self.budget_exhausted,
                'inside_area_fraction': self.inside, 'outside_area_fraction': self.outside,
                'proven_decreasing_on_universe': self.proven_decreasing,
                'where_exact': BOUND_NOTE}


def _nodes(lo: float, hi: float, cells: int, beyond: float) -> list[float]:
    nodes, _ = _axis_grid(lo, hi, cells, beyond)
    out = {float(x) for x in nodes}
    if nodes[0] < 0.0 < nodes[-1]:
        out.add(0.0)
    return sorted(out)


def classify_cell(bounds: SystemBounds, plant_gain: float, e0: float, e1: float, d0: float,
                  d1: float) -> str:
    """
    Status of dV/dt on [e0, e1] x [d0, d1] (one sign of e_dot: d0 >= 0 or d1 <= 0).

    With e_dot >= 0, dV/dt <= 0 iff g = e + c U <= 0 at the points with e_dot > 0, so the end
    on e_dot = 0 is left open in the enclosure of U. ``violated``: dV/dt > 0 at every point of
    the cell off e_dot = 0.
    """
    if d0 < 0.0 < d1:
        raise ValueError(f'cell e_dot [{d0}, {d1}]: must not straddle e_dot = 0')
    opens = ((False, False), (d0 == 0.0, d1 == 0.0))
    u_lo, u_hi = bounds.output_range(((e0, e1), (d0, d1)), opens)
    cu = sorted((plant_gain * u_lo, plant_gain * u_hi))
    g_lo, g_hi = e0 + cu[0], e1 + cu[1]
    if d0 >= 0.0:
        return CERTIFIED if g_hi <= 0.0 else VIOLATED if g_lo > 0.0 else UNDECIDED
    return CERTIFIED if g_lo >= 0.0 else VIOLATED if g_hi < 0.0 else UNDECIDED


def bound_cells(system: Any, plant_gain: float, cells: int = 16, beyond: float = 0.25,
                depth: int = 10, budget: int = 40000) -> CellCertificate:
    """
    Certify the sign of dV/dt cell by cell, bisecting undecided cells up to ``depth`` splits.

    ``system`` must be a FuzzySystem (rules and sets are read); the initial grid is ``cells``
    per universe plus the ``beyond`` band, with nodes at the universe bounds and at 0. A cell
    is split across its longer side (relative to the universe widths); at most ``budget``
    cells are evaluated.
    """
    bounds = SystemBounds(system)
    (e_lo, e_hi), (d_lo, d_hi) = system.input_ranges
    es = _nodes(e_lo, e_hi, cells, beyond)
    ds = _nodes(d_lo, d_hi, cells, beyond)
    we, wd = e_hi - e_lo, d_hi - d_lo
    todo = [(a, b, c, d, 0) for a, b in zip(es, es[1:]) for c, d in zip(ds, ds[1:])]
    done: list[tuple[float, float, float, float, str]] = []
    evaluated = 0
    reached = 0
    exhausted = False
    while todo:
        e0, e1, d0, d1, level = todo.pop()
        status = classify_cell(bounds, plant_gain, e0, e1, d0, d1)
        evaluated += 1
        reached = max(reached, level)
        if status != UNDECIDED or level >= depth:
            done.append((e0, e1, d0, d1, status))
            continue
        if evaluated + len(todo) + 2 > budget:
            exhausted = True
            done.append((e0, e1, d0, d1, status))
            continue
        if (e1 - e0) / we >= (d1 - d0) / wd:
            mid = 0.5 * (e0 + e1)
            todo += [(e0, mid, d0, d1, level + 1), (mid, e1, d0, d1, level + 1)]
        else:
            mid = 0.5 * (d0 + d1)
            todo += [(e0, e1, d0, mid, level + 1), (e0, e1, mid, d1, level + 1)]
    tol = 1e-12 * max(we, wd)
    areas = {True: dict.fromkeys((CERTIFIED, VIOLATED, UNDECIDED), 0.0),
             False: dict.fromkeys((CERTIFIED, VIOLATED, UNDECIDED), 0.0)}
    for e0, e1, d0, d1, status in done:
        inside = (e0 >= e_lo - tol and e1 <= e_hi + tol and d0 >= d_lo - tol
                  and d1 <= d_hi + tol)
        areas[inside][status] += (e1 - e0) * (d1 - d0)

    def fractions(area: dict[str, float]) -> dict[str, float]:
        total = sum(area.values())
        return {k: (v / total if total else 0.0) for k, v in area.items()}
    return CellCertificate((len(es) - 1, len(ds) - 1), depth, done, fractions(areas[True]),
                           fractions(areas[False]), reached, exhausted)


def certify_controller(systems: Mapping[str, RuleBase], vehicle: VehicleParameters,
                       **options: Any) -> dict[str, AxisCertificate]:
    """Check the roll, pitch and yaw rule bases with the vehicle's plant gains."""
    gains = plant_gains(vehicle)
    return {axis: certify_axis(systems[axis], gains[axis], axis, **options) for axis in AXES
            if axis in systems}


@dataclass(frozen=True)
class FullPlantEvidence:
    """The controller's dV/dt monitoring over a closed-loop run on the full plant, per axis."""

    scenario: str
    updates: int
    positive_fraction: tuple[float, float, float]
    max_positive_rate: tuple[float, float, float]

    def as_dict(self) -> dict[str, Any]:
        """Return the evidence as JSON-ready data."""
        return {'scenario': self.scenario, 'updates': self.updates,
                'positive_rate_fraction': dict(zip(AXES, self.positive_fraction)),
                'max_positive_rate': dict(zip(AXES, self.max_positive_rate))}


def full_plant_evidence(rates: Sequence[Sequence[float]], scenario: str = '') -> FullPlantEvidence:
    """
    Summarise per-update dV/dt (``ControlOutput.lyapunov_rate``) of a fuzzy-law run.

    On the full plant (rigid body, gyroscopic terms, motor lag, mixer, sampling) the paper's
    V is measured, not proven; this is what the report sets beside the partial-model check.
    """
    values = np.asarray(rates, dtype=float).reshape(-1, 3)
    positive = values > 0.0
    fraction = tuple(float(f) for f in positive.mean(axis=0)) if len(values) else (0.0,) * 3
    largest = tuple(float(v) for v in np.where(positive, values, 0.0).max(axis=0, initial=0.0))
    return FullPlantEvidence(scenario, len(values), fraction, largest)  # type: ignore[arg-type]


def _number(value: float) -> str:
    return 'inf' if value == math.inf else '-inf' if value == -math.inf else f'{value:.4g}'


def format_text(certificates: Mapping[str, AxisCertificate], fuzzy_file: str = '',
                vehicle_name: str = '', evidence: Optional[FullPlantEvidence] = None) -> str:
    """Return the human-readable report (with the full-plant evidence beside it, if given)."""
    lines = [f'Lyapunov check of {fuzzy_file or "a rule base"}'
             + (f' on vehicle {vehicle_name}' if vehicle_name else ''),
             "partial model e'' = c U, V = (e^2 + e_dot^2)/2, dV/dt = e_dot (e + c U)", '']
    for cert in certificates.values():
        (e_lo, e_hi), (d_lo, d_hi) = cert.universe
        lines.append(f'{cert.axis}: c = {cert.plant_gain:.4g}; universe e [{e_lo:g}, {e_hi:g}] '
                     f'x e_dot [{d_lo:g}, {d_hi:g}], grid {cert.grid[0]} x {cert.grid[1]} over '
                     f'e [{cert.region[0][0]:g}, {cert.region[0][1]:g}], refined '
                     f'{cert.refined_cells} sign-change cells {cert.refinement}x'
                     f'{cert.refinement}, {cert.evaluations} evaluations')
        inside = cert.inside
        if inside.positive_points:
            lines.append(f'  dV/dt > 0 inside the universes: {inside.positive_points} points, '
                         f'{100 * inside.positive_area_fraction:.2f} % of the cells, max '
                         f'{inside.max_positive:.3g} at (e, e_dot) = '
                         f'({inside.max_positive_at[0]:.4g}, {inside.max_positive_at[1]:.4g})')
            for name, box in inside.boxes.items():
                lines.append(f'    {name}: e [{box[0]:.4g}, {box[1]:.4g}], e_dot '
                             f'[{box[2]:.4g}, {box[3]:.4g}]')
        else:
            lines.append('  dV/dt <= 0 at every evaluated point inside the universes')
        outside = cert.outside
        lines.append(f'  outside the universes (inputs clipped): dV/dt > 0 at '
                     f'{outside.positive_points} of {outside.points} points'
                     + (f', max {outside.max_positive:.3g}' if outside.positive_points else ''))
        if cert.equilibria:
            spans = ', '.join(f'[{a:.4g}, {b:.4g}]' for a, b in cert.equilibria)
            lines.append(f'  dV/dt = 0 on e_dot = 0, and U(e, 0) = 0 for e in {spans}: every '
                         '(e, 0) there is an equilibrium of the partial model (LaSalle: stable, '
                         'not asymptotically stable)')
        else:
            lines.append('  dV/dt = 0 on e_dot = 0, where U(e, 0) != 0 except at e = 0: no '
                         'other equilibrium')
        if cert.orbit_radii:
            lines.append(f'  closed orbits inside dV/dt = 0 at radii {cert.orbit_radii}')
        if cert.asymptotic:
            verdict = 'asymptotically stable (only the origin is invariant in dV/dt = 0)'
        elif not cert.decreasing:
            verdict = 'does not apply: dV/dt > 0 somewhere in the universes'
        else:
            verdict = 'stable, not asymptotically stable: other invariant sets in dV/dt = 0'
        lines.append(f'  LaSalle on the grid: {verdict}')
        if cert.gain_range is None:
            where = (f' (U = 0 where e e_dot > 0, e.g. at {cert.gain_range_blocked_at})'
                     if cert.gain_range_blocked_at else
                     ' (the bound grows without limit as e_dot -> 0: U(e, e_dot) -> 0 there)')
            lines.append(f'  no plant gain c makes dV/dt <= 0 on the whole universe{where}')
        else:
            low, high = cert.gain_range
            scale = cert.gain_scale
            lines.append(f'  dV/dt <= 0 on the whole universe for c in [{_number(low)}, '
                         f"{_number(high)}]; the vehicle's c = {cert.plant_gain:.4g} is "
                         + (f'inside: c may be scaled by {_number(scale[0])} to '
                            f'{_number(scale[1])} (inertia by {_number(1 / scale[1])} to '
                            f'{_number(1 / scale[0])} times)' if scale else 'OUTSIDE'))
        if cert.bound is not None:
            b = cert.bound
            lines.append(f'  cell bounds (a proof on the certified cells): initial grid '
                         f'{b.grid[0]} x {b.grid[1]} over the region, split at e_dot = 0, '
                         f'bisected up to {b.max_depth} times, {len(b.cells)} cells'
                         + (' (cell budget exhausted)' if b.budget_exhausted else ''))
            for name, part in (('inside the universes', b.inside),
                               ('outside (inputs clipped)', b.outside)):
                lines.append(f'    {name}: dV/dt <= 0 certified on '
                             f'{100 * part[CERTIFIED]:.3f} % of the area, > 0 certified on '
                             f'{100 * part[VIOLATED]:.3f} %, undecided '
                             f'{100 * part[UNDECIDED]:.3f} %')
        if evidence is not None and cert.axis in AXES:
            index = AXES.index(cert.axis)
            lines.append(f'  full plant ({evidence.scenario}, {evidence.updates} updates): '
                         f'measured dV/dt > 0 at {100 * evidence.positive_fraction[index]:.1f} '
                         f'% of the updates, max {evidence.max_positive_rate[index]:.3g}')
        lines.append('')
    lines.append('A grid is evidence, not proof. The cell bounds are a proof on the cells they '
                 'certify: ' + BOUND_NOTE + '.')
    return '\n'.join(lines)


def write_sign_map(certificates: Mapping[str, AxisCertificate], path: str) -> str:
    """Write the sign map of dV/dt over the (e, e_dot) plane per axis; return ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle
    figure, axes = pyplot.subplots(1, len(certificates), figsize=(4.2 * len(certificates), 4),
                                   squeeze=False)
    colours = ListedColormap(['#4c9be8', '#eeeeee', '#e8574c'])
    for ax, cert in zip(axes[0], certificates.values()):
        scale = max(abs(cert.dv_values).max(), 1e-300)
        sign = np.where(cert.dv_values > 1e-12 * scale, 1,
                        np.where(cert.dv_values < -1e-12 * scale, -1, 0))
        ax.pcolormesh(cert.e_values, cert.rate_values, sign.T, cmap=colours, vmin=-1, vmax=1,
                      shading='nearest')
        (e_lo, e_hi), (d_lo, d_hi) = cert.universe
        ax.add_patch(Rectangle((e_lo, d_lo), e_hi - e_lo, d_hi - d_lo, fill=False, lw=1.2))
        if cert.bound is not None:
            for e0, e1, d0, d1, status in cert.bound.cells:
                if status != CERTIFIED:
                    ax.add_patch(Rectangle((e0, d0), e1 - e0, d1 - d0, fill=False, lw=0.6,
                                           hatch='////' if status == UNDECIDED else 'xx',
                                           edgecolor='k' if status == UNDECIDED else 'm'))
        for a, b in cert.equilibria:
            ax.plot([a, b], [0.0, 0.0], color='k', lw=2.5)
        ax.set_title(f'{cert.axis}: sign of dV/dt (c = {cert.plant_gain:.3g})')
        ax.set_xlabel('e')
        ax.set_ylabel('e_dot')
    figure.text(0.01, 0.01, 'red: dV/dt > 0, blue: < 0, grey: = 0; box: input universes; '
                'black: equilibria (e, 0); hatched: cells the bound leaves undecided (//) or '
                'proves dV/dt > 0 (xx), all others proven dV/dt <= 0', fontsize=7)
    figure.tight_layout(rect=(0, 0.04, 1, 1))
    figure.savefig(path, dpi=110)
    pyplot.close(figure)
    return path


def evaluate_function(function: Callable[[float, float], float],
                      ranges: Sequence[tuple[float, float]]) -> RuleBase:
    """Wrap a plain U(e, e_dot) (inputs clipped to ``ranges``) as a rule base, for tests."""
    class Wrapped:
        input_ranges = tuple(ranges)

        def evaluate(self, *inputs: float) -> float:
            clipped = [min(max(x, lo), hi) for x, (lo, hi) in zip(inputs, ranges)]
            return function(*clipped)
    return Wrapped()  # type: ignore[return-value]
