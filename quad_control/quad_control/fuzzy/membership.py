"""
Membership functions with the MATLAB Fuzzy Logic Toolbox (= scikit-fuzzy) definitions.

Seed paper Eqs. (10)-(13), read with the errata of ERRATA_AND_PARAMETERS.md:

- ``trapmf(a, b, c, d)``: 0 outside [a, d], linear up on [a, b], 1 on [b, c], linear down on
  [c, d]. Degenerate shoulders work: with a == b the value at x == a is 1 (and with c == d
  the value at x == d is 1), as in scikit-fuzzy.
- ``gaussmf(mean, sigma)``: exp(-(x - mean)^2 / (2 sigma^2)); Eq. (11) lost the square.
- ``zmf(a, b)``: 1 for x <= a, 1 - 2((x - a)/(b - a))^2 up to (a + b)/2,
  2((x - b)/(b - a))^2 up to b, 0 for x >= b.
- ``smf(a, b)``: the mirror image, 1 (not 0 as printed in Eq. (13)) for x >= b.
- ``trimf(a, b, c)``: ``trapmf(a, b, b, c)`` (not used by the paper; cheap to offer).

Besides a fast scalar closure (``value``), every function exposes its analytic pieces
(:class:`Segment`: formula, antiderivatives of mu and y*mu, inverse) so that the centroid can
be integrated exactly instead of sampled.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Optional

Value = Callable[[float], float]
Primitives = Callable[[float], 'tuple[float, float]']
Cut = Callable[[float], 'tuple[float, float, float]']

INF = math.inf

#: Parameter names per membership type, in the order of the MATLAB/scikit-fuzzy signatures.
PARAMETERS: dict[str, tuple[str, ...]] = {
    'trapmf': ('a', 'b', 'c', 'd'),
    'trimf': ('a', 'b', 'c'),
    'gaussmf': ('mean', 'sigma'),
    'zmf': ('a', 'b'),
    'smf': ('a', 'b'),
}


# ---------------------------------------------------------------------------------------------
# Scalar reference definitions (readable; the engine uses the closures below).

def trapmf(x: float, a: float, b: float, c: float, d: float) -> float:
    """Trapezoid; a == b (c == d) gives a vertical shoulder whose top point has value 1."""
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    if x < d:
        return (d - x) / (d - c)
    return 1.0 if c == d else 0.0


def trimf(x: float, a: float, b: float, c: float) -> float:
    """Triangle, i.e. a trapezoid with b == c."""
    return trapmf(x, a, b, b, c)


def gaussmf(x: float, mean: float, sigma: float) -> float:
    """Gaussian exp(-(x - mean)^2 / (2 sigma^2)) (scikit-fuzzy argument order)."""
    return math.exp(-(x - mean) ** 2 / (2.0 * sigma * sigma))


def zmf(x: float, a: float, b: float) -> float:
    """Z-shaped spline: 1 left of a, 0 right of b, two quadratic halves between."""
    if x <= a:
        return 1.0
    if x >= b:
        return 0.0
    w = b - a
    if x < 0.5 * (a + b):
        return 1.0 - 2.0 * ((x - a) / w) ** 2
    return 2.0 * ((x - b) / w) ** 2


def smf(x: float, a: float, b: float) -> float:
    """S-shaped spline: 0 left of a, 1 right of b (erratum 4), two quadratic halves between."""
    if x <= a:
        return 0.0
    if x >= b:
        return 1.0
    w = b - a
    if x <= 0.5 * (a + b):
        return 2.0 * ((x - a) / w) ** 2
    return 1.0 - 2.0 * ((x - b) / w) ** 2


def check_parameters(kind: str, params: Mapping[str, float]) -> Optional[tuple[str, str]]:
    """
    Return ``(parameter, what is allowed)`` for the first invalid parameter, else None.

    Values are assumed to be finite floats already; this checks the shape constraints only.
    """
    if kind in ('trapmf', 'trimf'):
        names = PARAMETERS[kind]
        for lower, upper in zip(names, names[1:]):
            if params[upper] < params[lower]:
                return upper, f'must be >= {lower} ({params[lower]!r})'
        if params[names[-1]] <= params['a']:
            return names[-1], f'must be > a ({params["a"]!r}): the set would be a single point'
        return None
    if kind == 'gaussmf':
        if params['sigma'] <= 0.0:
            return 'sigma', 'must be > 0'
        return None
    if kind in ('zmf', 'smf'):
        if params['b'] <= params['a']:
            return 'b', f'must be > a ({params["a"]!r})'
        return None
    return 'type', 'must be one of ' + ', '.join(PARAMETERS)


# ---------------------------------------------------------------------------------------------
# Analytic pieces.

class Segment:
    """
    One analytic piece of a membership function on [x0, x1].

    ``value`` is the formula valid on the closed interval (so piece-end values are the
    one-sided limits even where the function jumps), ``primitives(x)`` returns antiderivatives
    (F, M) of mu and of x*mu, ``inverse(t)`` the x in the piece where mu = t, and ``cut(t)``
    returns (x, F(x), M(x)) at that x in one call (the centroid's hot path). Both are None for
    constant pieces. The pieces are monotone, so the inverse is unique.
    """

    __slots__ = ('x0', 'x1', 'value', 'primitives', 'inverse', 'cut')

    def __init__(self, x0: float, x1: float, value: Value, primitives: Primitives,
                 inverse: Optional[Value], cut: Optional[Cut] = None) -> None:
        self.x0 = x0
        self.x1 = x1
        self.value = value
        self.primitives = primitives
        self.inverse = inverse
        self.cut = cut


def _constant(x0: float, x1: float, c: float) -> Segment:
    def value(x: float) -> float:
        return c

    def primitives(x: float) -> tuple[float, float]:
        return c * x, 0.5 * c * x * x

    return Segment(x0, x1, value, primitives, None)


def _linear(x0: float, x1: float, zero: float, slope: float) -> Segment:
    """Linear piece mu = slope (x - zero)."""
    def value(x: float) -> float:
        return slope * (x - zero)

    def primitives(x: float) -> tuple[float, float]:
        u = x - zero
        return 0.5 * slope * u * u, slope * x * x * (x / 3.0 - 0.5 * zero)

    def inverse(t: float) -> float:
        return zero + t / slope

    def cut(t: float) -> tuple[float, float, float]:
        u = t / slope
        x = zero + u
        return x, 0.5 * t * u, slope * x * x * (x / 3.0 - 0.5 * zero)

    return Segment(x0, x1, value, primitives, inverse, cut)


def _quadratic(x0: float, x1: float, base: float, q: float, r: float, side: float) -> Segment:
    """Quadratic piece mu = base + q (x - r)^2 on one side of r (side +1 right, -1 left)."""
    def value(x: float) -> float:
        u = x - r
        return base + q * u * u

    def primitives(x: float) -> tuple[float, float]:
        u = x - r
        u3 = u * u * u
        return base * x + q * u3 / 3.0, 0.5 * base * x * x + q * (0.25 * u3 * u + r * u3 / 3.0)

    def inverse(t: float) -> float:
        s = (t - base) / q
        return r + side * math.sqrt(s if s > 0.0 else 0.0)

    sqrt = math.sqrt

    def cut(t: float) -> tuple[float, float, float]:
        s = (t - base) / q
        u = side * sqrt(s if s > 0.0 else 0.0)
        x = r + u
        u3 = u * u * u
        return (x, base * x + q * u3 / 3.0,
                0.5 * base * x * x + q * (0.25 * u3 * u + r * u3 / 3.0))

    return Segment(x0, x1, value, primitives, inverse, cut)


def _gaussian_half(x0: float, x1: float, mean: float, sigma: float, side: float) -> Segment:
    """One monotone half of a Gaussian (side -1: rising half, +1: falling half)."""
    k = 0.5 / (sigma * sigma)
    scale = 1.0 / (sigma * math.sqrt(2.0))
    area = sigma * math.sqrt(0.5 * math.pi)
    s2 = sigma * sigma
    exp = math.exp
    erfc = math.erfc

    def value(x: float) -> float:
        u = x - mean
        return exp(-k * u * u)

    # The antiderivative constant differs per half so that F -> 0 in that half's tail:
    # F = int_-inf^x g on the rising half, -int_x^inf g on the falling half. Tail integrals are
    # then computed without cancellation (F(b) - F(a) with both tiny, not both near 2 area).
    tail = -side

    def primitives(x: float) -> tuple[float, float]:
        u = x - mean
        f = tail * area * erfc(side * u * scale)
        return f, mean * f - s2 * exp(-k * u * u)

    def inverse(t: float) -> float:
        if t >= 1.0:
            return mean
        return mean + side * sigma * math.sqrt(-2.0 * math.log(t))

    sqrt, log = math.sqrt, math.log
    width = side * sigma

    def cut(t: float) -> tuple[float, float, float]:
        # At the cut mu(x) = t, so the exp of the moment primitive is t itself.
        u = width * sqrt(-2.0 * log(t)) if t < 1.0 else 0.0
        f = tail * area * erfc(side * u * scale)
        return mean + u, f, mean * f - s2 * t

    return Segment(x0, x1, value, primitives, inverse, cut)


# ---------------------------------------------------------------------------------------------
# Membership function objects.

class MembershipFunction:
    """
    A named-parameter membership function: fast ``value`` closure plus analytic pieces.

    ``segments`` cover (-inf, inf) in order; every shape here is quasi-concave (its
    super-level sets are intervals), which the exact centroid relies on.
    """

    kind = ''

    def __init__(self, value: Value, segments: tuple[Segment, ...],
                 params: Mapping[str, float]) -> None:
        self.value = value
        self.segments = segments
        self.params = dict(params)

    def __call__(self, x: float) -> float:
        """Membership degree of x."""
        return self.value(x)

    def inline_source(self, x: str, out: str) -> Optional[list[str]]:
        """
        Python statements computing ``out = value(x)`` with the same float operations.

        Used by the engine's code generator to avoid a call per membership; only numbers
        (``repr`` of floats, which round-trips exactly) and the two given names appear.
        None means: call ``value`` instead.
        """
        return None

    def breakpoints(self) -> list[float]:
        """Finite ends of the analytic pieces."""
        points = {s.x0 for s in self.segments} | {s.x1 for s in self.segments}
        return sorted(p for p in points if math.isfinite(p))

    def __repr__(self) -> str:
        args = ', '.join(f'{k}={v!r}' for k, v in self.params.items())
        return f'{self.kind}({args})'

    def __reduce__(self) -> tuple:
        # Closures do not pickle: rebuild from type and parameters (multiprocessing, copy).
        return make_membership, (self.kind, self.params)


def _validated(kind: str, params: Mapping[str, float]) -> None:
    problem = check_parameters(kind, params)
    if problem is not None:
        raise ValueError(f'{kind}: {problem[0]} {problem[1]}')


class Trapezoid(MembershipFunction):
    """``trapmf(a, b, c, d)``."""

    kind = 'trapmf'

    def __init__(self, a: float, b: float, c: float, d: float) -> None:
        _validated('trapmf', {'a': a, 'b': b, 'c': c, 'd': d})
        up = 1.0 / (b - a) if b > a else 0.0
        down = 1.0 / (d - c) if d > c else 0.0

        def value(x: float) -> float:
            if x < b:
                return (x - a) * up if x > a else 0.0
            if x <= c:
                return 1.0
            if x < d:
                return (d - x) * down
            return 0.0

        self._inline = (a, b, c, d, up, down)
        segments = [_constant(-INF, a, 0.0)]
        if b > a:
            segments.append(_linear(a, b, a, up))
        if c > b:
            segments.append(_constant(b, c, 1.0))
        if d > c:
            segments.append(_linear(c, d, d, -down))
        segments.append(_constant(d, INF, 0.0))
        super().__init__(value, tuple(segments), {'a': a, 'b': b, 'c': c, 'd': d})

    def inline_source(self, x: str, out: str) -> Optional[list[str]]:
        """Inline form of ``value`` (see the base class)."""
        a, b, c, d, up, down = (repr(v) for v in self._inline)
        return [f'if {x} < {b}:',
                f'    {out} = ({x} - ({a})) * {up} if {x} > {a} else 0.0',
                f'elif {x} <= {c}:', f'    {out} = 1.0',
                f'elif {x} < {d}:', f'    {out} = ({d} - {x}) * {down}',
                'else:', f'    {out} = 0.0']


class Triangle(Trapezoid):
    """``trimf(a, b, c)`` = ``trapmf(a, b, b, c)``."""

    kind = 'trimf'

    def __init__(self, a: float, b: float, c: float) -> None:
        _validated('trimf', {'a': a, 'b': b, 'c': c})
        super().__init__(a, b, b, c)
        self.params = {'a': a, 'b': b, 'c': c}


class Gaussian(MembershipFunction):
    """``gaussmf(mean, sigma)``."""

    kind = 'gaussmf'

    def __init__(self, mean: float, sigma: float) -> None:
        _validated('gaussmf', {'mean': mean, 'sigma': sigma})
        k = 0.5 / (sigma * sigma)
        exp = math.exp

        def value(x: float) -> float:
            u = x - mean
            return exp(-k * u * u)

        segments = (_gaussian_half(-INF, mean, mean, sigma, -1.0),
                    _gaussian_half(mean, INF, mean, sigma, 1.0))
        super().__init__(value, segments, {'mean': mean, 'sigma': sigma})
        self._inline = (mean, k)

    def inline_source(self, x: str, out: str) -> Optional[list[str]]:
        """Inline form of ``value`` (see the base class); needs ``exp`` in the namespace."""
        mean, k = (repr(v) for v in self._inline)
        return [f'{out} = {x} - ({mean})', f'{out} = exp(-{k} * {out} * {out})']


class ZShape(MembershipFunction):
    """``zmf(a, b)``."""

    kind = 'zmf'

    def __init__(self, a: float, b: float) -> None:
        _validated('zmf', {'a': a, 'b': b})
        mid = 0.5 * (a + b)
        q = 2.0 / ((b - a) * (b - a))

        def value(x: float) -> float:
            if x <= a:
                return 1.0
            if x >= b:
                return 0.0
            if x < mid:
                u = x - a
                return 1.0 - q * u * u
            u = x - b
            return q * u * u

        segments = (_constant(-INF, a, 1.0), _quadratic(a, mid, 1.0, -q, a, 1.0),
                    _quadratic(mid, b, 0.0, q, b, -1.0), _constant(b, INF, 0.0))
        super().__init__(value, segments, {'a': a, 'b': b})
        self._inline = (a, b, mid, q)

    def inline_source(self, x: str, out: str) -> Optional[list[str]]:
        """Inline form of ``value`` (see the base class)."""
        a, b, mid, q = (repr(v) for v in self._inline)
        return [f'if {x} <= {a}:', f'    {out} = 1.0',
                f'elif {x} >= {b}:', f'    {out} = 0.0',
                f'elif {x} < {mid}:', f'    {out} = {x} - ({a})',
                f'    {out} = 1.0 - {q} * {out} * {out}',
                'else:', f'    {out} = {x} - ({b})', f'    {out} = {q} * {out} * {out}']


class SShape(MembershipFunction):
    """``smf(a, b)``."""

    kind = 'smf'

    def __init__(self, a: float, b: float) -> None:
        _validated('smf', {'a': a, 'b': b})
        mid = 0.5 * (a + b)
        q = 2.0 / ((b - a) * (b - a))

        def value(x: float) -> float:
            if x <= a:
                return 0.0
            if x >= b:
                return 1.0
            if x <= mid:
                u = x - a
                return q * u * u
            u = x - b
            return 1.0 - q * u * u

        segments = (_constant(-INF, a, 0.0), _quadratic(a, mid, 0.0, q, a, 1.0),
                    _quadratic(mid, b, 1.0, -q, b, -1.0), _constant(b, INF, 1.0))
        super().__init__(value, segments, {'a': a, 'b': b})
        self._inline = (a, b, mid, q)

    def inline_source(self, x: str, out: str) -> Optional[list[str]]:
        """Inline form of ``value`` (see the base class)."""
        a, b, mid, q = (repr(v) for v in self._inline)
        return [f'if {x} <= {a}:', f'    {out} = 0.0',
                f'elif {x} >= {b}:', f'    {out} = 1.0',
                f'elif {x} <= {mid}:', f'    {out} = {x} - ({a})',
                f'    {out} = {q} * {out} * {out}',
                'else:', f'    {out} = {x} - ({b})', f'    {out} = 1.0 - {q} * {out} * {out}']


_CLASSES: dict[str, Callable[..., MembershipFunction]] = {
    'trapmf': Trapezoid, 'trimf': Triangle, 'gaussmf': Gaussian, 'zmf': ZShape, 'smf': SShape,
}


def make_membership(kind: str, params: Mapping[str, float]) -> MembershipFunction:
    """Build a membership function from its type name and parameters given by name."""
    try:
        cls = _CLASSES[kind]
    except KeyError:
        raise ValueError(f'unknown membership type {kind!r}') from None
    return cls(*(float(params[name]) for name in PARAMETERS[kind]))
