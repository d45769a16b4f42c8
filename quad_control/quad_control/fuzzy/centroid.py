"""
Exact centroid of a Mamdani aggregate max_k min(h_k, mu_k(y)) on the output universe.

Method (exact, no sampling at run time). For reals, max(g_1..g_n) equals the
inclusion-exclusion sum over non-empty subsets S of (-1)^(|S|+1) min_{k in S} g_k. With
g_k = min(h_k, mu_k) each term is min(t_S, m_S(y)), where t_S = min_{k in S} h_k is a number
and m_S = min_{k in S} mu_k is a fixed function. So the area and first moment of the aggregate
are signed sums of A_S(t) = int min(t, m_S) dy and M_S(t) = int y min(t, m_S) dy.

m_S is quasi-concave (a min of quasi-concave sets), so {m_S >= t} is one interval [L, R] and
  A_S(t) = t (R - L) + int_lo^L m_S + int_R^hi m_S,
and likewise for M_S. At load time each m_S is cut into analytic pieces (set breakpoints plus
pairwise crossings, bisected once), with cumulative integrals at every piece end. At run time
L and R come from a bisect over the piece-end values and one analytic inverse per side
(linear, square root, or sqrt(-2 ln t)), the partial integrals from the pieces' closed-form
antiderivatives (polynomials, math.erfc), both in one call (Segment.cut). If t is at least the
peak of m_S the term is a precomputed constant.

Only sets with h_k > 0 enter, and subsets whose m_S vanishes on the universe are dropped at load
time, so the paper's systems need 1 to 3 terms per evaluation (2 or 3 active sets).
Cost grows as 2^(active sets): fine for the usual 3-7 sets per output.
"""

from __future__ import annotations

from bisect import bisect_left
from operator import itemgetter
from typing import Callable, Optional, Sequence

from quad_control.fuzzy.envelope import crossings, lower_envelope, Piece
from quad_control.fuzzy.membership import MembershipFunction

#: A term maps the clip levels (indexed by set) to its signed (area, first moment).
Term = Callable[[Sequence[float]], 'tuple[float, float]']

#: Upper limit on output sets: the exact centroid is O(2^active sets).
MAX_OUTPUT_SETS = 16


class ClippedMin:
    """A_S(t), M_S(t) for one subset S: integrals of min(t, m_S) over the universe."""

    def __init__(self, pieces: Sequence[Piece]) -> None:
        values = [(seg.value(y0), seg.value(y1)) for y0, y1, seg in pieces]
        prim = [(seg.primitives(y0), seg.primitives(y1)) for y0, y1, seg in pieces]
        areas = [p1[0] - p0[0] for p0, p1 in prim]
        moments = [p1[1] - p0[1] for p0, p1 in prim]
        self.area = sum(areas)
        self.moment = sum(moments)
        self.peak = max(max(v) for v in values)
        # Split at the first point where the peak is reached: left flank non-decreasing,
        # right flank (including any plateau) non-increasing.
        k = next(i for i, v in enumerate(values) if self.peak in v)
        if values[k][0] == self.peak:
            n_left, self.split = k, pieces[k][0]
        else:
            n_left, self.split = k + 1, pieces[k][1]
        self._check_quasi_concave(values, n_left)

        # Left flank, key = value at piece end; entry = what the run time needs.
        self.left_keys: list[float] = []
        self.left: list[tuple] = []
        cum_a = cum_m = 0.0
        for i in range(n_left):
            (y0, _, seg), (v0, v1), ((f0, m0), _) = pieces[i], values[i], prim[i]
            self.left_keys.append(v1)
            self.left.append((v0, y0, seg.cut, cum_a - f0, cum_m - m0, cum_a, cum_m))
            cum_a += areas[i]
            cum_m += moments[i]
        self.left_all = (cum_a, cum_m)

        # Right flank walked from hi leftwards, key = value at piece start (non-decreasing).
        self.right_keys: list[float] = []
        self.right: list[tuple] = []
        cum_a = cum_m = 0.0
        for i in range(len(pieces) - 1, n_left - 1, -1):
            (_, y1, seg), (v0, v1), (_, (f1, m1)) = pieces[i], values[i], prim[i]
            self.right_keys.append(v0)
            self.right.append((v1, y1, seg.cut, cum_a + f1, cum_m + m1, cum_a, cum_m))
            cum_a += areas[i]
            cum_m += moments[i]
        self.right_all = (cum_a, cum_m)

    @staticmethod
    def _check_quasi_concave(values: list[tuple[float, float]], n_left: int) -> None:
        flat = [v for pair in values for v in pair]
        cut = 2 * n_left
        tol = 1e-9
        rising = all(b >= a - tol for a, b in zip(flat[:cut], flat[1:cut]))
        falling = all(b <= a + tol for a, b in zip(flat[cut:], flat[cut + 1:]))
        if not (rising and falling):
            raise ArithmeticError('min-envelope is not quasi-concave (internal error)')

    def make_term(self, members: Sequence[int], sign: float) -> Term:
        """Closure: levels -> sign * (A_S(t), M_S(t)) with t = min of the members' levels."""
        peak = self.peak
        full = (sign * self.area, sign * self.moment)
        left, left_keys, n_left = self.left, self.left_keys, len(self.left)
        right, right_keys, n_right = self.right, self.right_keys, len(self.right)
        split = self.split
        left_all_a, left_all_m = self.left_all
        right_all_a, right_all_m = self.right_all
        get = itemgetter(*members)
        single = len(members) == 1

        def term(levels: Sequence[float]) -> tuple[float, float]:
            t = get(levels) if single else min(get(levels))
            if t >= peak:
                return full
            i = bisect_left(left_keys, t)
            if i < n_left:
                v0, y0, cut, off_a, off_m, cum_a, cum_m = left[i]
                if v0 >= t:
                    lft, a_l, m_l = y0, cum_a, cum_m
                else:
                    lft, f, m = cut(t)
                    a_l, m_l = off_a + f, off_m + m
            else:
                lft, a_l, m_l = split, left_all_a, left_all_m
            j = bisect_left(right_keys, t)
            if j < n_right:
                v1, y1, cut, off_a, off_m, cum_a, cum_m = right[j]
                if v1 >= t:
                    rgt, a_r, m_r = y1, cum_a, cum_m
                else:
                    rgt, f, m = cut(t)
                    a_r, m_r = off_a - f, off_m - m
            else:
                rgt, a_r, m_r = split, right_all_a, right_all_m
            w = t * (rgt - lft)
            return (sign * (w + a_l + a_r),
                    sign * (0.5 * w * (rgt + lft) + m_l + m_r))

        return term


class ExactCentroid:
    """Exact centroid of max_k min(h_k, mu_k) over [lo, hi] for a fixed list of sets."""

    def __init__(self, sets: Sequence[MembershipFunction], lo: float, hi: float) -> None:
        if not 1 <= len(sets) <= MAX_OUTPUT_SETS:
            raise ValueError(f'between 1 and {MAX_OUTPUT_SETS} output sets are supported')
        self.sets = tuple(sets)
        self.lo, self.hi = lo, hi
        n = len(sets)
        self._cross = {(i, j): crossings(sets[i], sets[j], lo, hi)
                       for i in range(n) for j in range(i + 1, n)}
        self._subset_terms: dict[int, Optional[Term]] = {}
        self._mask_terms: dict[int, tuple[Term, ...]] = {}
        self.table: Optional[list[tuple[Term, ...]]] = None
        if n <= 6:
            self.table = [self.terms(mask) for mask in range(1 << n)]

    def _subset_term(self, subset: int) -> Optional[Term]:
        if subset not in self._subset_terms:
            members = [k for k in range(len(self.sets)) if subset >> k & 1]
            term = None
            # A superset of a vanishing subset vanishes too.
            if all(self._subset_term(subset & ~(1 << k)) is not None
                   for k in members if subset & ~(1 << k)):
                cross = {(a, b): self._cross[(members[a], members[b])]
                         for a in range(len(members)) for b in range(a + 1, len(members))}
                pieces = lower_envelope([self.sets[k] for k in members], self.lo, self.hi,
                                        cross)
                clipped = ClippedMin(pieces)
                if clipped.peak > 0.0 and clipped.area > 0.0:
                    sign = 1.0 if len(members) % 2 else -1.0
                    term = clipped.make_term(members, sign)
            self._subset_terms[subset] = term
        return self._subset_terms[subset]

    def terms(self, mask: int) -> tuple[Term, ...]:
        """Terms to sum when exactly the sets in bit ``mask`` have a positive clip level."""
        found = self._mask_terms.get(mask)
        if found is None:
            out = []
            sub = mask
            while sub:
                term = self._subset_term(sub)
                if term is not None:
                    out.append(term)
                sub = (sub - 1) & mask
            found = self._mask_terms[mask] = tuple(out)
        return found

    def area_moment(self, levels: Sequence[float]) -> tuple[float, float]:
        """Area and first moment of the aggregate for clip levels ``levels`` (one per set)."""
        mask = 0
        for k, h in enumerate(levels):
            if h > 0.0:
                mask |= 1 << k
        area = moment = 0.0
        for term in self.terms(mask):
            a, m = term(levels)
            area += a
            moment += m
        return area, moment

    def centroid(self, levels: Sequence[float]) -> Optional[float]:
        """Centroid, or None when the aggregate is empty (no positive level)."""
        area, moment = self.area_moment(levels)
        if not area > 0.0:
            return None
        return min(max(moment / area, self.lo), self.hi)
