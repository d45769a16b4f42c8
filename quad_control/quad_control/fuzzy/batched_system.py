"""
A Mamdani system evaluated for N vehicles at once, with the scalar engine's exact centroid.

:class:`BatchedFuzzySystem` takes a :class:`~quad_control.fuzzy.engine.FuzzySystem` as the
template (its sets, rules and output) and per-vehicle scale factors: one per input variable
and one for the output. A scale ``s`` dilates a variable's universe and every set on it
(positions and widths times ``s``): what :func:`scaled_fuzzy_system` writes as an ordinary
FuzzySystem, the scalar reference of that vehicle.

* Inputs: clipped to each vehicle's universe, memberships with per-vehicle parameters,
  computed with the operations of the engine's generated code (``inline_source``), rules
  (AND = min, OR = max) and clip levels as the engine does.
* Output: the exact centroid of :mod:`quad_control.fuzzy.centroid`, vectorised. The clip
  levels do not depend on the output scale, so the centroid is taken on the template's output
  sets (their pieces, crossings and cumulative integrals built once at load time by the
  scalar code itself) and multiplied by the vehicle's output scale; an unscaled vehicle gets
  the scalar engine's operations. Per subset S of output sets with a non-vanishing min
  envelope, each vehicle whose sets in S all fire gets the closed form A_S(t), M_S(t) with
  t = min of their levels (bisect over piece-end values, the analytic inverse of the piece,
  its closed-form antiderivatives), summed over S in the order of the scalar engine (its
  submask enumeration is descending, ours too), so no sampling and no discretised sum.

erfc has no numpy ufunc: the Gaussian cuts use scipy's (``erfc='scipy'``, the default) or
libm's own ``math.erfc`` per element (``erfc='libm'``: the scalar engine's values bit for
bit, at a Python call per element).
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Sequence

import numpy as np

from quad_control.fuzzy.centroid import ClippedMin
from quad_control.fuzzy.engine import FuzzySystem, Variable
from quad_control.fuzzy.envelope import crossings, lower_envelope
from quad_control.fuzzy.membership import make_membership, MembershipFunction

#: Parameters that are positions or widths on the variable's axis (all of them, today).
_SCALED = {'trapmf': ('a', 'b', 'c', 'd'), 'trimf': ('a', 'b', 'c'),
           'gaussmf': ('mean', 'sigma'), 'zmf': ('a', 'b'), 'smf': ('a', 'b')}

_libm_erfc = np.frompyfunc(math.erfc, 1, 1)
#: Which erfc the Gaussian cuts use: libm's (the scalar engine's, bit for bit; a Python call
#: per element) or scipy's ufunc (about 20 times faster; differs from libm's in the last
#: bits, well within 1e-15 of the centroid).
ERFC = ('libm', 'scipy')


def _erfc_function(name: str) -> Callable[[np.ndarray], np.ndarray]:
    if name == 'libm':
        return lambda x: _libm_erfc(x).astype(np.float64)
    if name == 'scipy':
        from scipy.special import erfc
        return erfc
    raise ValueError(f'erfc = {name!r}: must be one of {", ".join(ERFC)}')


def _scaled_variable(variable: Variable, scale: float) -> Variable:
    lo, hi = variable.universe
    sets = {name: make_membership(mf.kind, {k: (v * scale if k in _SCALED[mf.kind] else v)
                                            for k, v in mf.params.items()})
            for name, mf in variable.sets.items()}
    return Variable(variable.name, (lo * scale, hi * scale), sets)


def scaled_fuzzy_system(template: FuzzySystem, input_scales: Sequence[float],
                        output_scale: float) -> FuzzySystem:
    """Return the template with each input and the output dilated by its scale (> 0)."""
    scales = [float(s) for s in input_scales]
    if len(scales) != len(template.inputs):
        raise ValueError(f'{template.name}: {len(scales)} input scales for '
                         f'{len(template.inputs)} inputs: must be equal')
    for s in (*scales, float(output_scale)):
        if not (math.isfinite(s) and s > 0.0):
            raise ValueError(f'{template.name}: scale {s}: must be a finite number > 0')
    inputs = [_scaled_variable(v, s) for v, s in zip(template.inputs, scales)]
    output = _scaled_variable(template.output, float(output_scale))
    return FuzzySystem(template.name, inputs, output, template.rules)


class _Membership:
    """One input set with per-vehicle parameters, evaluated as its inline_source."""

    def __init__(self, kind: str, params: Sequence[dict[str, float]]) -> None:
        self.kind = 'trapmf' if kind == 'trimf' else kind
        if kind == 'trimf':
            params = [{'a': p['a'], 'b': p['b'], 'c': p['b'], 'd': p['c']} for p in params]

        def col(values: Sequence[float]) -> np.ndarray:
            return np.array(values, dtype=np.float64)

        if self.kind == 'trapmf':
            self.a = col([p['a'] for p in params])
            self.b = col([p['b'] for p in params])
            self.c = col([p['c'] for p in params])
            self.d = col([p['d'] for p in params])
            self.up = col([1.0 / (p['b'] - p['a']) if p['b'] > p['a'] else 0.0
                           for p in params])
            self.down = col([1.0 / (p['d'] - p['c']) if p['d'] > p['c'] else 0.0
                             for p in params])
        elif self.kind == 'gaussmf':
            self.mean = col([p['mean'] for p in params])
            self.k = col([0.5 / (p['sigma'] * p['sigma']) for p in params])
        elif self.kind in ('zmf', 'smf'):
            self.a = col([p['a'] for p in params])
            self.b = col([p['b'] for p in params])
            self.mid = col([0.5 * (p['a'] + p['b']) for p in params])
            self.q = col([2.0 / ((p['b'] - p['a']) * (p['b'] - p['a'])) for p in params])
        else:
            raise ValueError(f'membership type {kind!r}: not batched')

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.kind == 'trapmf':
            a, b, c, d = self.a, self.b, self.c, self.d
            rising = np.where(x > a, (x - a) * self.up, 0.0)
            falling = np.where(x < d, (d - x) * self.down, 0.0)
            return np.where(x < b, rising, np.where(x <= c, 1.0, falling))
        if self.kind == 'gaussmf':
            u = x - self.mean
            return np.exp(-self.k * u * u)
        a, b, q = self.a, self.b, self.q
        ua = x - a
        ub = x - b
        if self.kind == 'zmf':
            inner = np.where(x < self.mid, 1.0 - q * ua * ua, q * ub * ub)
            return np.where(x <= a, 1.0, np.where(x >= b, 0.0, inner))
        inner = np.where(x <= self.mid, q * ua * ua, 1.0 - q * ub * ub)
        return np.where(x <= a, 0.0, np.where(x >= b, 1.0, inner))


# -- vectorised cuts of the analytic pieces (membership._linear/_quadratic/_gaussian_half) ----
Cut = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _linear_cut(zero: float, slope: float) -> Cut:
    def cut(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = t / slope
        x = zero + u
        return x, 0.5 * t * u, slope * x * x * (x / 3.0 - 0.5 * zero)
    return cut


def _quadratic_cut(base: float, q: float, r: float, side: float) -> Cut:
    def cut(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = (t - base) / q
        u = side * np.sqrt(np.where(s > 0.0, s, 0.0))
        x = r + u
        u3 = u * u * u
        return (x, base * x + q * u3 / 3.0,
                0.5 * base * x * x + q * (0.25 * u3 * u + r * u3 / 3.0))
    return cut


def _gaussian_cut(mean: float, sigma: float, side: float,
                  erfc: Callable[[np.ndarray], np.ndarray]) -> Cut:
    scale = 1.0 / (sigma * math.sqrt(2.0))
    area = sigma * math.sqrt(0.5 * math.pi)
    s2 = sigma * sigma
    tail = -side
    width = side * sigma

    def cut(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        below = t < 1.0
        u = np.where(below, width * np.sqrt(-2.0 * np.log(np.where(below, t, 1.0))), 0.0)
        f = tail * area * erfc(side * u * scale)
        return mean + u, f, mean * f - s2 * t
    return cut


def _segment_cuts(mf: MembershipFunction, erfc: Callable[[np.ndarray], np.ndarray]
                  ) -> list[Optional[Cut]]:
    """Vectorised ``cut`` of each of ``mf.segments`` (None for constant pieces)."""
    p = mf.params
    if mf.kind in ('trapmf', 'trimf'):
        a, b = p['a'], p['b']
        c, d = (p['b'], p['c']) if mf.kind == 'trimf' else (p['c'], p['d'])
        out: list[Optional[Cut]] = [None]
        if b > a:
            out.append(_linear_cut(a, 1.0 / (b - a)))
        if c > b:
            out.append(None)
        if d > c:
            out.append(_linear_cut(d, -(1.0 / (d - c))))
        return out + [None]
    if mf.kind == 'gaussmf':
        return [_gaussian_cut(p['mean'], p['sigma'], -1.0, erfc),
                _gaussian_cut(p['mean'], p['sigma'], 1.0, erfc)]
    a, b = p['a'], p['b']
    q = 2.0 / ((b - a) * (b - a))
    if mf.kind == 'zmf':
        return [None, _quadratic_cut(1.0, -q, a, 1.0), _quadratic_cut(0.0, q, b, -1.0), None]
    if mf.kind == 'smf':
        return [None, _quadratic_cut(0.0, q, a, 1.0), _quadratic_cut(1.0, -q, b, -1.0), None]
    raise ValueError(f'membership type {mf.kind!r}: not batched')


class _SubsetTerm:
    """sign * (A_S(t), M_S(t)) of one subset, vectorised over t (ClippedMin.make_term)."""

    def __init__(self, members: list[int], clipped: ClippedMin,
                 cuts: dict[int, Cut]) -> None:
        self.members = members
        self.sign = 1.0 if len(members) % 2 else -1.0
        self.peak = clipped.peak
        self.full = (self.sign * clipped.area, self.sign * clipped.moment)
        self.split = clipped.split
        self.left_all = clipped.left_all
        self.right_all = clipped.right_all
        self.left_keys = np.array(clipped.left_keys, dtype=np.float64)
        self.right_keys = np.array(clipped.right_keys, dtype=np.float64)
        self.left = self._table(clipped.left, cuts, clipped.split, clipped.left_all)
        self.right = self._table(clipped.right, cuts, clipped.split, clipped.right_all)

    @staticmethod
    def _table(entries: list, cuts: dict[int, Cut], split: float,
               total: tuple[float, float]) -> tuple:
        """
        Flank entries as gather arrays, plus a last row for "beyond every key".

        Row i: (value at the piece's inner end, that end, offsets of the cut, cumulative
        integrals); the last row (value +inf: never cut) is (split, flank total).
        """
        inf = math.inf
        value = np.array([e[0] for e in entries] + [inf])
        end = np.array([e[1] for e in entries] + [split])
        off_a = np.array([e[3] for e in entries] + [0.0])
        off_m = np.array([e[4] for e in entries] + [0.0])
        cum_a = np.array([e[5] for e in entries] + [total[0]])
        cum_m = np.array([e[6] for e in entries] + [total[1]])
        cut = [(k, cuts[id(e[2])]) for k, e in enumerate(entries) if id(e[2]) in cuts]
        return value, end, off_a, off_m, cum_a, cum_m, cut

    @staticmethod
    def _flank(t: np.ndarray, keys: np.ndarray, table: tuple, sign: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ClippedMin.make_term's bisect and cut on one flank, every vehicle at once."""
        value, end, off_a, off_m, cum_a, cum_m, cuts = table
        i = np.searchsorted(keys, t, side='left')
        y, fa, fm = end[i], cum_a[i], cum_m[i]
        part = np.flatnonzero(value[i] < t)
        if part.size:
            ip = i[part]
            tp = t[part]
            for k, cut in cuts:
                sel = ip == k if len(cuts) > 1 else slice(None)
                x, f, m = cut(tp[sel])
                if not x.size:
                    continue
                where = part[sel]
                y[where] = x
                if sign > 0:
                    fa[where], fm[where] = off_a[k] + f, off_m[k] + m
                else:
                    fa[where], fm[where] = off_a[k] - f, off_m[k] - m
        return y, fa, fm

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lft, a_l, m_l = self._flank(t, self.left_keys, self.left, 1.0)
        rgt, a_r, m_r = self._flank(t, self.right_keys, self.right, -1.0)
        w = t * (rgt - lft)
        sign = self.sign
        area = sign * (w + a_l + a_r)
        moment = sign * (0.5 * w * (rgt + lft) + m_l + m_r)
        full = t >= self.peak
        if full.any():
            area[full] = self.full[0]
            moment[full] = self.full[1]
        return area, moment


class BatchedCentroid:
    """ExactCentroid of a fixed list of output sets, for N clip-level vectors at once."""

    def __init__(self, sets: Sequence[MembershipFunction], lo: float, hi: float,
                 erfc: str = 'scipy') -> None:
        self.sets = tuple(sets)
        function = _erfc_function(erfc)
        self.lo, self.hi = lo, hi
        n = len(sets)
        cross = {(i, j): crossings(sets[i], sets[j], lo, hi)
                 for i in range(n) for j in range(i + 1, n)}
        cuts: dict[int, Cut] = {}
        for mf in sets:
            for segment, cut in zip(mf.segments, _segment_cuts(mf, function)):
                if cut is not None:
                    cuts[id(segment.cut)] = cut
                    self._check_cut(segment, cut)
        vanishing: dict[int, bool] = {}
        terms: dict[int, _SubsetTerm] = {}
        for subset in range(1, 1 << n):  # increasing: every proper subset decided first
            members = [k for k in range(n) if subset >> k & 1]
            smaller = [subset & ~(1 << k) for k in members if subset & ~(1 << k)]
            if any(vanishing[s] for s in smaller):
                vanishing[subset] = True
                continue
            sub_cross = {(a, b): cross[(members[a], members[b])]
                         for a in range(len(members)) for b in range(a + 1, len(members))}
            pieces = lower_envelope([sets[k] for k in members], lo, hi, sub_cross)
            clipped = ClippedMin(pieces)
            vanishing[subset] = not (clipped.peak > 0.0 and clipped.area > 0.0)
            if not vanishing[subset]:
                terms[subset] = _SubsetTerm(members, clipped, cuts)
        # The scalar engine sums the terms of a mask in descending submask order.
        self.terms = [terms[s] for s in sorted(terms, reverse=True)]

    @staticmethod
    def _check_cut(segment: object, cut: Cut) -> None:
        """Our cut must be the scalar piece's (a changed membership module fails loudly)."""
        for t in (0.01, 0.3, 0.7, 0.99):
            want = segment.cut(t)  # type: ignore[attr-defined]
            got = [float(v[0]) for v in cut(np.array([t]))]
            if any(abs(g - w) > 1e-12 * max(1.0, abs(w)) for g, w in zip(got, want)):
                raise ArithmeticError(f'batched centroid: cut({t}) = {got}, scalar {want}: '
                                      'membership pieces changed (internal error)')

    def area_moment(self, levels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return area and first moment (N,) of the aggregates for clip levels (sets, N)."""
        count = levels.shape[1]
        area = np.zeros(count)
        moment = np.zeros(count)
        positive = levels > 0.0
        for term in self.terms:
            members = term.members
            active = positive[members[0]]
            t = levels[members[0]]
            for k in members[1:]:
                active = active & positive[k]
                t = np.minimum(t, levels[k])
            index = np.flatnonzero(active)
            if index.size == 0:
                continue
            a, m = term(t[index])
            area[index] += a
            moment[index] += m
        return area, moment


class BatchedFuzzySystem:
    """One Mamdani system, N vehicles, per-vehicle input and output scales."""

    def __init__(self, template: FuzzySystem, count: int,
                 input_scales: Optional[np.ndarray] = None,
                 output_scales: Optional[np.ndarray] = None, erfc: str = 'scipy') -> None:
        n_in = len(template.inputs)
        scales_in = (np.ones((n_in, count)) if input_scales is None
                     else np.array(input_scales, dtype=np.float64).reshape(n_in, count))
        scales_out = (np.ones(count) if output_scales is None
                      else np.array(output_scales, dtype=np.float64).reshape(count))
        if not (np.isfinite(scales_in).all() and (scales_in > 0).all()
                and np.isfinite(scales_out).all() and (scales_out > 0).all()):
            raise ValueError(f'{template.name}: fuzzy scales: must be finite numbers > 0')
        self.template = template
        self.count = count
        self.output_scales = scales_out
        self.unscaled_output = bool((scales_out == 1.0).all())
        # Universes per vehicle, each bound computed as scaled_fuzzy_system computes it.
        self.input_lo = np.array([[v.universe[0] * s for s in scales_in[i]]
                                  for i, v in enumerate(template.inputs)])
        self.input_hi = np.array([[v.universe[1] * s for s in scales_in[i]]
                                  for i, v in enumerate(template.inputs)])
        lo, hi = template.output_range
        self.out_lo, self.out_hi = lo, hi
        self.middle = np.array([0.5 * (lo * s + hi * s) for s in scales_out])
        # Input memberships used by some rule, per-vehicle parameters.
        self.memberships: dict[tuple[int, str], _Membership] = {}
        for rule in template.rules:
            for name, set_name in rule.antecedents:
                i = template.input_names.index(name)
                if (i, set_name) in self.memberships:
                    continue
                mf = template.inputs[i].sets[set_name]
                per_vehicle = [{k: (v * float(s) if k in _SCALED[mf.kind] else v)
                                for k, v in mf.params.items()} for s in scales_in[i]]
                self.memberships[(i, set_name)] = _Membership(mf.kind, per_vehicle)
        names = list(template.output.sets)
        self.rules = [([(template.input_names.index(a), s) for a, s in rule.antecedents],
                       rule.connective, names.index(rule.consequent))
                      for rule in template.rules]
        self.set_count = len(names)
        self.centroid = BatchedCentroid(list(template.output.sets.values()), lo, hi, erfc)

    def levels(self, *inputs: np.ndarray) -> np.ndarray:
        """Return the clip level of every output set (sets, N), inputs clipped to universes."""
        xs = []
        for i, x in enumerate(inputs):
            x = np.asarray(x, dtype=np.float64)
            if np.isnan(x).any():
                raise ValueError(f'{self.template.name}: fuzzy input '
                                 f'{self.template.input_names[i]!r} is NaN')
            xs.append(np.minimum(np.maximum(x, self.input_lo[i]), self.input_hi[i]))
        degrees = {key: mf(xs[key[0]]) for key, mf in self.memberships.items()}
        levels = np.zeros((self.set_count, self.count))
        fired = [False] * self.set_count
        for clauses, connective, out in self.rules:
            values = [degrees[c] for c in clauses]
            strength = values[0]
            for v in values[1:]:
                strength = (np.minimum(strength, v) if connective == 'and'
                            else np.maximum(strength, v))
            levels[out] = np.maximum(levels[out], strength) if fired[out] else strength
            fired[out] = True
        return levels

    def evaluate_detailed(self, *inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the outputs (N,) and whether a rule fired (N,), as FuzzySystem does."""
        levels = self.levels(*inputs)
        area, moment = self.centroid.area_moment(levels)
        fired = area > 0.0
        y = np.divide(moment, area, out=np.zeros(self.count), where=fired)
        y = np.minimum(np.maximum(y, self.out_lo), self.out_hi)
        if not self.unscaled_output:
            y = y * self.output_scales
        return np.where(fired, y, self.middle), fired

    def evaluate(self, *inputs: np.ndarray) -> np.ndarray:
        """Return the outputs (N,)."""
        return self.evaluate_detailed(*inputs)[0]
