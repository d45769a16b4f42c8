"""
Sound enclosure of a Mamdani system's output over a box of inputs (the certify cell bound).

For a two-input cell [e0, e1] x [d0, d1] the engine's output U (min implication, max
aggregation, exact centroid, inputs clipped to their universes) is enclosed in an interval:

1. Antecedent memberships. Every membership shape of :mod:`membership` (trapmf, trimf, gaussmf,
   zmf, smf) is a chain of monotone analytic pieces, so its range over an interval is the hull
   of its values at the interval's ends, at the breakpoints inside, and the one-sided limits of
   each piece there: EXACT (as inf and sup) for every supported kind, jumps included.
2. Rule strengths. ``and`` = min, ``or`` = max of the clause intervals. The two inputs vary
   independently on a rectangle and each input appears at most once in a rule, so this is
   EXACT per rule. A set's clip level (max over its rules) gets the hull [max lo, max hi]:
   the upper end is exact, the lower end sound but possibly low (the rules are correlated).
3. Centroid. Each point of the cell has an aggregate f between L = max_k min(lo_k, mu_k) and
   H = max_k min(hi_k, mu_k) pointwise. The centroid range over ALL functions between L and H
   is the interval type-2 (Karnik-Mendel) centroid: c(f) >= s for every such f iff
   phi(s) = int_{y<s} (y - s) H + int_{y>s} (y - s) L >= 0, and c(f) <= s iff
   psi(s) = int_{y<s} (y - s) L + int_{y>s} (y - s) H <= 0. phi and psi are monotone in s and
   are integrated in closed form on the analytic pieces of L and H (breakpoints, level cuts by
   the pieces' exact inverses, pairwise crossings of output sets by the engine's sampling and
   bisection, :func:`envelope.crossings`: two crossings of one pair closer than 1/64 of a
   piece could be missed, as in the engine's own centroid, an error of second order);
   the bounds are the bisected switch points, kept on the verified side, then widened by
   ``ROUNDING`` of the output width for floating-point rounding (this is not outward-rounded
   interval arithmetic). This encloses U soundly, but not tightly: the set of functions
   between L and H is larger than the set of aggregates, and is very loose when a lower level
   is 0 (then L carries no shape and the bound tends to the support of H).
4. No rule fires: unless some rule is positive at every point of the cell (checked exactly on
   the monotone pieces), the engine's default, the middle of the output universe, joins the
   enclosure.

Half-open intervals (``open_low``/``open_high``) exclude an end, for the certify cells that
touch e_dot = 0, where dV/dt = e_dot (e + c U) is 0 whatever U is.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Optional, Sequence

from quad_control.fuzzy.envelope import crossings, pieces_on
from quad_control.fuzzy.membership import MembershipFunction

#: Widening of the centroid bounds, as a fraction of the output universe, for float rounding.
ROUNDING = 1e-9
#: Widening of non-zero membership bounds for float rounding (formulas differ in the last bit).
MEMBERSHIP_ROUNDING = 1e-12
#: Bisection steps for a switch point (the output width / 2^60 is below float resolution).
STEPS = 60


class Range:
    """Range [lo, hi] of a membership over an interval and whether it is > 0 at every point."""

    __slots__ = ('lo', 'hi', 'positive')

    def __init__(self, lo: float, hi: float, positive: bool) -> None:
        self.lo, self.hi, self.positive = lo, hi, positive

    def __repr__(self) -> str:
        return f'Range({self.lo!r}, {self.hi!r}, positive={self.positive})'


def membership_range(mf: MembershipFunction, x0: float, x1: float, open_low: bool = False,
                     open_high: bool = False) -> Range:
    """
    Exact inf and sup of ``mf`` over [x0, x1] (an open end excluded), and positivity.

    Exact for every kind here: the pieces are monotone (constant, linear, quadratic, Gaussian
    half), so a piece's range on a sub-interval lies between its values at the ends.
    """
    if x1 < x0:
        raise ValueError(f'interval [{x0}, {x1}]: must have x0 <= x1')
    if x1 == x0:
        v = mf.value(x0)
        return Range(v, v, v > 0.0)
    values: list[float] = []
    positive = True
    if not open_low:
        values.append(mf.value(x0))
    if not open_high:
        values.append(mf.value(x1))
    for seg in mf.segments:
        a, b = max(seg.x0, x0), min(seg.x1, x1)
        if not b > a:
            continue
        va, vb = seg.value(a), seg.value(b)
        values += (va, vb)
        if seg.inverse is None:          # constant piece
            positive = positive and va > 0.0
        else:                            # strictly monotone: interior strictly between
            positive = positive and max(va, vb) > 0.0
        if x0 < b < x1:
            actual = mf.value(b)         # the value at a breakpoint inside (jumps)
            values.append(actual)
            positive = positive and actual > 0.0
    for end, is_open in ((x0, open_low), (x1, open_high)):
        if not is_open:
            positive = positive and mf.value(end) > 0.0
    lo, hi = min(values), max(values)
    # Pieces and the engine's closures are different float formulas for the same value:
    # widen non-zero ends by MEMBERSHIP_ROUNDING (zeros are exact constants; 1 is the top).
    if lo > 0.0:
        lo = max(0.0, lo - MEMBERSHIP_ROUNDING)
    if hi > 0.0:
        hi = min(1.0, hi + MEMBERSHIP_ROUNDING) if hi < 1.0 else hi
    return Range(lo, hi, positive)


def _clip(x0: float, x1: float, lo: float, hi: float, open_low: bool, open_high: bool
          ) -> tuple[float, float, bool, bool]:
    """Clip [x0, x1] to [lo, hi] as the engine clips inputs (an end that moved is closed)."""
    c0, c1 = min(max(x0, lo), hi), min(max(x1, lo), hi)
    return c0, c1, open_low and c0 == x0 and c0 < c1, open_high and c1 == x1 and c0 < c1


class _Piecewise:
    """A function given by pieces (y0, y1, F) with F(y) -> (int f, int y f): partial integrals."""

    def __init__(self, pieces: list[tuple[float, float, object]]) -> None:
        self.starts = [p[0] for p in pieces]
        self.pieces = pieces
        self.cum: list[tuple[float, float]] = []
        area = moment = 0.0
        for y0, y1, prim in pieces:
            self.cum.append((area, moment))
            (fa, ma), (fb, mb) = prim(y0), prim(y1)  # type: ignore[operator]
            area += fb - fa
            moment += mb - ma
        self.area, self.moment = area, moment

    def upto(self, s: float) -> tuple[float, float]:
        """Area and first moment on [lo, s]."""
        if not self.pieces or s <= self.starts[0]:
            return 0.0, 0.0
        i = bisect_right(self.starts, s) - 1
        y0, y1, prim = self.pieces[i]
        s = min(s, y1)
        (fa, ma), (fs, ms) = prim(y0), prim(s)  # type: ignore[operator]
        area, moment = self.cum[i]
        return area + fs - fa, moment + ms - ma


def _constant_primitive(h: float):  # noqa: ANN202 - a closure
    def prim(y: float) -> tuple[float, float]:
        return h * y, 0.5 * h * y * y
    return prim


class OutputBounds:
    """Centroid enclosure for one output variable (sets fixed; levels given per call)."""

    def __init__(self, sets: Sequence[MembershipFunction], lo: float, hi: float) -> None:
        self.sets = tuple(sets)
        self.lo, self.hi = lo, hi
        self.pieces = [pieces_on(mf, lo, hi) for mf in self.sets]
        self.starts = [[p[0] for p in ps] for ps in self.pieces]
        cuts = {lo, hi}
        for ps in self.pieces:
            cuts.update(y for p in ps for y in p[:2])
        for i in range(len(sets)):
            for j in range(i + 1, len(sets)):
                cuts.update(crossings(sets[i], sets[j], lo, hi))
        self.cuts = sorted(cuts)
        #: an output set with no positive part on the universe: firing it alone gives area 0
        self.empty_set = any(max(max(s.value(a), s.value(b)) for a, b, s in ps) <= 0.0
                             for ps in self.pieces)
        #: centroid ranges already computed, by (low, high, may_not_fire): the range is a pure
        #: function of the levels, and cells on flat or zero parts of the input sets share them
        #: (certify's cells repeat a level vector 5 to 100 times)
        self._ranges: dict[tuple[tuple[float, ...], tuple[float, ...], bool],
                           tuple[float, float]] = {}

    def aggregate(self, levels: Sequence[float]) -> _Piecewise:
        """Pieces of max_k min(levels[k], mu_k) on the universe, with exact primitives."""
        points = set(self.cuts)
        for h in set(levels):
            if not h > 0.0:
                continue
            for ps in self.pieces:
                for a, b, seg in ps:
                    if seg.inverse is None:
                        continue
                    va, vb = seg.value(a), seg.value(b)
                    if min(va, vb) < h < max(va, vb):
                        points.add(min(max(seg.inverse(h), a), b))
        ordered = sorted(points)
        out: list[tuple[float, float, object]] = []
        for u, v in zip(ordered, ordered[1:]):
            if not v > u:
                continue
            mid = 0.5 * (u + v)
            best, best_value, best_prim = -1, 0.0, None
            for k, h in enumerate(levels):
                if not h > 0.0:
                    continue
                ps = self.pieces[k]
                seg = ps[max(bisect_right(self.starts[k], mid) - 1, 0)][2]
                mu = seg.value(mid)
                value = h if h <= mu else mu
                if value > best_value:
                    best, best_value = k, value
                    best_prim = _constant_primitive(h) if h <= mu else seg.primitives
            if best >= 0:
                out.append((u, v, best_prim))
        return _Piecewise(out)

    def centroid_range(self, low: Sequence[float], high: Sequence[float],
                       may_not_fire: bool) -> tuple[float, float]:
        """Enclosure of the centroid for levels in [low[k], high[k]] (default if may not fire)."""
        key = (tuple(low), tuple(high), bool(may_not_fire))
        found = self._ranges.get(key)
        if found is None:
            found = self._ranges[key] = self._centroid_range(low, high, may_not_fire)
        return found

    def _centroid_range(self, low: Sequence[float], high: Sequence[float],
                        may_not_fire: bool) -> tuple[float, float]:
        """Compute :meth:`centroid_range` (not memoised)."""
        lo, hi = self.lo, self.hi
        middle = 0.5 * (lo + hi)
        upper = self.aggregate(high)
        if not upper.area > 0.0:
            return middle, middle
        lower = self.aggregate(low)
        la, lm = lower.area, lower.moment

        def phi(s: float) -> float:   # min over f of int (y - s) f: H left of s, L right
            ua, um = upper.upto(s)
            a, m = lower.upto(s)
            return (um - s * ua) + (lm - m) - s * (la - a)

        def psi(s: float) -> float:   # max over f of int (y - s) f: L left of s, H right
            a, m = lower.upto(s)
            ua, um = upper.upto(s)
            return (m - s * a) + (upper.moment - um) - s * (upper.area - ua)

        a, b = lo, hi                 # phi(lo) >= 0: lo is a lower bound; keep a verified
        for _ in range(STEPS):
            mid = 0.5 * (a + b)
            if phi(mid) >= 0.0:
                a = mid
            else:
                b = mid
        bottom = a
        a, b = lo, hi                 # psi(hi) <= 0: hi is an upper bound; keep b verified
        for _ in range(STEPS):
            mid = 0.5 * (a + b)
            if psi(mid) <= 0.0:
                b = mid
            else:
                a = mid
        top = b
        margin = ROUNDING * (hi - lo)
        bottom, top = max(lo, bottom - margin), min(hi, top + margin)
        if may_not_fire or (self.empty_set and not lower.area > 0.0):
            bottom, top = min(bottom, middle), max(top, middle)
        return bottom, top


class SystemBounds:
    """Output enclosure of a :class:`~quad_control.fuzzy.engine.FuzzySystem` over input boxes."""

    def __init__(self, system: object) -> None:
        self.system = system
        inputs = system.inputs  # type: ignore[attr-defined]
        self.ranges = tuple(system.input_ranges)  # type: ignore[attr-defined]
        index = {v.name: i for i, v in enumerate(inputs)}
        out_names = list(system.output.sets)  # type: ignore[attr-defined]
        self.rules = [(rule.connective, out_names.index(rule.consequent),
                       [(index[name], inputs[index[name]].sets[set_name])
                        for name, set_name in rule.antecedents])
                      for rule in system.rules]  # type: ignore[attr-defined]
        lo, hi = system.output_range  # type: ignore[attr-defined]
        self.output = OutputBounds(list(system.output.sets.values()),  # type: ignore
                                   lo, hi)
        self.n_sets = len(out_names)

    def levels(self, box: Sequence[tuple[float, float]],
               open_ends: Optional[Sequence[tuple[bool, bool]]] = None
               ) -> tuple[list[float], list[float], bool]:
        """Clip-level intervals per output set and whether every point fires some rule."""
        opens = open_ends or [(False, False)] * len(box)
        clipped = [_clip(x0, x1, lo, hi, o0, o1)
                   for (x0, x1), (lo, hi), (o0, o1) in zip(box, self.ranges, opens)]
        cache: dict[tuple[int, int], Range] = {}
        low = [0.0] * self.n_sets
        high = [0.0] * self.n_sets
        fires = False
        for connective, k, clauses in self.rules:
            ranges = []
            for i, mf in clauses:
                key = (i, id(mf))
                found = cache.get(key)
                if found is None:
                    c0, c1, o0, o1 = clipped[i]
                    found = cache[key] = membership_range(mf, c0, c1, o0, o1)
                ranges.append(found)
            if connective == 'and':
                r_lo = min(r.lo for r in ranges)
                r_hi = min(r.hi for r in ranges)
                positive = all(r.positive for r in ranges)
            else:
                r_lo = max(r.lo for r in ranges)
                r_hi = max(r.hi for r in ranges)
                positive = any(r.positive for r in ranges)
            low[k] = max(low[k], r_lo)
            high[k] = max(high[k], r_hi)
            fires = fires or positive
        return low, high, fires

    def output_range(self, box: Sequence[tuple[float, float]],
                     open_ends: Optional[Sequence[tuple[bool, bool]]] = None
                     ) -> tuple[float, float]:
        """Sound enclosure [U_lo, U_hi] of the system's output over the box."""
        low, high, fires = self.levels(box, open_ends)
        return self.output.centroid_range(low, high, not fires)


def interval_product(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Product of two intervals (corners)."""
    products = [x * y for x in a for y in b]
    return min(products), max(products)
