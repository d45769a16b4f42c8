"""
Pure-Python Mamdani fuzzy system with an exact centroid.

AND = min, OR = max, implication = min, aggregation = max, centroid defuzzification.
Semantics (MATLAB Fuzzy Logic Toolbox / scikit-fuzzy, except that the centroid is computed
exactly instead of on a sampled universe):

- every crisp input is clipped to its universe first (NaN is refused with ValueError);
- a rule's strength is the min (``and``) or max (``or``) of its clause memberships; a set's
  clip level is the max over the rules that conclude it;
- the output is the centroid over the output universe of max_k min(h_k, mu_k(y));
- when no rule fires (every clip level is 0; for the paper's systems that is e_dot == 0,
  where both e_dot sets are 0), the output is the middle of the output universe (what MATLAB
  returns; 0 for the paper's symmetric universes) and ``evaluate_detailed`` reports
  ``fired=False``. scikit-fuzzy raises instead.

Speed: at construction the fuzzification, rule and clip-level stage is compiled into one
straight-line Python function (generated from indices and float literals only: no text from
the system description ends up in the code; memberships are inlined with the same float
operations as their closures), and the centroid into precomputed per-subset closures (see
:mod:`quad_control.fuzzy.centroid`). ``evaluate`` and ``evaluate_detailed`` are these compiled
functions, bound per instance.

Firing strengths (for diagnostics, never in the default hot path): ``rule_strengths(*inputs)``
returns every rule's strength (rule order of ``rules``) from the fuzzification and rule stage
alone, without the centroid. ``record_strengths(True)`` swaps ``evaluate`` and
``evaluate_detailed`` for generated variants that also keep the strengths of each call in
``last_strengths`` (same float operations, so the outputs are bit-identical; the cost is one
tuple per call); ``record_strengths(False)`` restores the plain functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable, Mapping, Optional, Sequence

from quad_control.fuzzy.centroid import ExactCentroid
from quad_control.fuzzy.errors import FuzzySystemError
from quad_control.fuzzy.membership import MembershipFunction
from quad_control.fuzzy.rules import Rule


@dataclass(frozen=True)
class Variable:
    """A linguistic variable: name, universe (lo, hi) and its fuzzy sets in order."""

    name: str
    universe: tuple[float, float]
    sets: Mapping[str, MembershipFunction] = field(default_factory=dict)


def _min_expr(names: Sequence[str]) -> str:
    if len(names) == 1:
        return names[0]
    if len(names) == 2:
        a, b = names
        return f'({a} if {a} < {b} else {b})'
    return f'min({", ".join(names)})'


def _max_expr(names: Sequence[str]) -> str:
    if len(names) == 1:
        return names[0]
    if len(names) == 2:
        a, b = names
        return f'({a} if {a} > {b} else {b})'
    return f'max({", ".join(names)})'


class FuzzySystem:
    """A Mamdani system with several inputs and one output."""

    def __init__(self, name: str, inputs: Sequence[Variable], output: Variable,
                 rules: Sequence[Rule]) -> None:
        self.name = name
        self.inputs = tuple(inputs)
        self.output = output
        self.rules = tuple(rules)
        self.input_names: tuple[str, ...] = tuple(v.name for v in self.inputs)
        self.input_ranges: tuple[tuple[float, float], ...] = tuple(
            (float(v.universe[0]), float(v.universe[1])) for v in self.inputs)
        lo, hi = float(output.universe[0]), float(output.universe[1])
        self.output_name = output.name
        self.output_range: tuple[float, float] = (lo, hi)
        self.output_set_names: tuple[str, ...] = tuple(output.sets)
        self._check()
        self.centroid = ExactCentroid(list(output.sets.values()), lo, hi)
        self._last: list[Optional[tuple[float, ...]]] = [None]
        (self.evaluate, self.evaluate_detailed, self._levels, self.rule_strengths,
         self._recording) = self._compile()  # type: ignore[method-assign]
        self._plain = (self.evaluate, self.evaluate_detailed)
        self.recording = False

    # The two methods below document the interface; __init__ replaces them per instance by
    # the compiled functions with the same signature and semantics.
    def evaluate(self, *inputs: float) -> float:
        """Crisp output for crisp inputs (positional, in ``input_names`` order)."""
        return self.evaluate_detailed(*inputs)[0]

    def evaluate_detailed(self, *inputs: float) -> tuple[float, bool]:
        """
        ``(output, fired)``; ``fired`` is False when no rule fired (output = midpoint).

        Also False in the degenerate case of strengths so small (~1e-320) that the aggregate's
        area underflows to 0.
        """
        raise NotImplementedError  # replaced in __init__

    def rule_strengths(self, *inputs: float) -> tuple[float, ...]:
        """Return the firing strength of every rule (order of ``rules``), without a centroid."""
        raise NotImplementedError  # replaced in __init__

    def record_strengths(self, on: bool = True) -> None:
        """Keep (or stop keeping) each evaluation's rule strengths in ``last_strengths``."""
        self.evaluate, self.evaluate_detailed = (  # type: ignore[method-assign]
            self._recording if on else self._plain)
        self.recording = bool(on)
        if not on:
            self._last[0] = None

    @property
    def last_strengths(self) -> Optional[tuple[float, ...]]:
        """Rule strengths of the last evaluation while recording, else None."""
        return self._last[0]

    def clip_levels(self, *inputs: float) -> dict[str, float]:
        """Clip level (max rule strength) of every output set, for diagnostics and plots."""
        return dict(zip(self.output_set_names, self._levels(*inputs)))

    def surface(self, xs: Sequence[float], ys: Sequence[float]) -> list[list[float]]:
        """
        Control surface of a two-input system: ``out[i][j] = evaluate(xs[j], ys[i])``.

        Rows follow the second input, as matplotlib's contour(xs, ys, out) expects.
        """
        if len(self.inputs) != 2:
            raise ValueError(f'surface needs a two-input system; {self.name!r} has '
                             f'{len(self.inputs)} inputs')
        ev = self.evaluate
        return [[ev(x, y) for x in xs] for y in ys]

    def __reduce__(self) -> tuple:
        # The compiled functions do not pickle: rebuild from the description.
        return FuzzySystem, (self.name, self.inputs, self.output, self.rules)

    def __repr__(self) -> str:
        return (f'FuzzySystem({self.name!r}, inputs={self.input_names}, '
                f'output={self.output_name!r}, rules={len(self.rules)})')

    # -----------------------------------------------------------------------------------------
    def _check(self) -> None:
        where = f'system {self.name!r}'
        if not self.inputs:
            raise FuzzySystemError(f'<in-memory>: {where}: needs at least one input')
        for v in (*self.inputs, self.output):
            lo, hi = v.universe
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise FuzzySystemError(f'<in-memory>: {where}: variable {v.name!r}: universe '
                                       'must be finite with lo < hi')
            if not v.sets:
                raise FuzzySystemError(f'<in-memory>: {where}: variable {v.name!r}: needs '
                                       'at least one set')
        names = {v.name: v for v in self.inputs}
        if len(names) != len(self.inputs):
            raise FuzzySystemError(f'<in-memory>: {where}: input names must be unique')
        for k, rule in enumerate(self.rules):
            bad = [c for c in rule.antecedents
                   if c[0] not in names or c[1] not in names[c[0]].sets]
            if bad or rule.consequent not in self.output.sets or not rule.antecedents:
                raise FuzzySystemError(f'<in-memory>: {where}: rule {k} refers to unknown '
                                       'inputs or sets')
            if rule.connective not in ('and', 'or'):
                raise FuzzySystemError(f'<in-memory>: {where}: rule {k}: connective must be '
                                       "'and' or 'or'")

    def _compile(self) -> tuple[Callable[..., float], Callable[..., tuple[float, bool]],
                                Callable[..., tuple[float, ...]], Callable[..., tuple[float, ...]],
                                tuple[Callable[..., float], Callable[..., tuple[float, bool]]]]:
        """Generate the hot path from indices; see the module docstring."""
        lo, hi = self.output_range
        ns: dict[str, object] = {'MID': 0.5 * (lo + hi), 'OUT_LO': lo, 'OUT_HI': hi,
                                 'TERMS': self.centroid.terms, 'TABLE': self.centroid.table,
                                 'min': min, 'max': max, 'exp': math.exp, 'LAST': self._last}
        args = ', '.join(f'x{i}' for i in range(len(self.inputs)))
        body: list[str] = []
        for i, (ilo, ihi) in enumerate(self.input_ranges):
            ns[f'LO{i}'], ns[f'HI{i}'] = ilo, ihi
            ns[f'NAN{i}'] = f'{self.name}: fuzzy input {self.input_names[i]!r} is NaN'
            body += [f'if x{i} < LO{i}:', f'    x{i} = LO{i}',
                     f'elif x{i} > HI{i}:', f'    x{i} = HI{i}',
                     f'elif x{i} != x{i}:', f'    raise ValueError(NAN{i})']
        # Memberships actually used by some rule, each evaluated once.
        set_index = {v.name: (i, list(v.sets)) for i, v in enumerate(self.inputs)}
        used: dict[tuple[int, int], str] = {}
        for rule in self.rules:
            for input_name, set_name in rule.antecedents:
                i, names = set_index[input_name]
                key = (i, names.index(set_name))
                if key not in used:
                    name = used[key] = f'm{i}_{key[1]}'
                    mf = self.inputs[i].sets[set_name]
                    inline = mf.inline_source(f'x{i}', name)
                    if inline is None:
                        ns[f'f{i}_{key[1]}'] = mf.value
                        inline = [f'{name} = f{i}_{key[1]}(x{i})']
                    body += inline
        # Rule strengths grouped by consequent set, then clip levels.
        out_sets = list(self.output.sets)
        strengths: list[list[str]] = [[] for _ in out_sets]
        for r, rule in enumerate(self.rules):
            terms = [used[(set_index[a][0], set_index[a][1].index(s))]
                     for a, s in rule.antecedents]
            expr = _min_expr(terms) if rule.connective == 'and' else _max_expr(terms)
            body.append(f'r{r} = {expr}')
            strengths[out_sets.index(rule.consequent)].append(f'r{r}')
        levels = []
        for k, rs in enumerate(strengths):
            body.append(f'h{k} = {_max_expr(rs)}' if rs else f'h{k} = 0.0')
            levels.append(f'h{k}')
        levels_tuple = '(' + ', '.join(levels) + ',)'
        mask = ' | '.join(f'((h{k} > 0.0) << {k})' for k, rs in enumerate(strengths) if rs)
        body += [f'mask = {mask or "0"}', 'if not mask:', '    return MID@NOFIRE@',
                 'terms = TABLE[mask]' if self.centroid.table is not None
                 else 'terms = TERMS(mask)',
                 f'h = {levels_tuple}', 'a = m = 0.0', 'for term in terms:',
                 '    da, dm = term(h)', '    a += da', '    m += dm',
                 'if a > 0.0:', '    y = m / a', '    if y < OUT_LO:', '        y = OUT_LO',
                 '    elif y > OUT_HI:', '        y = OUT_HI', '    return y@FIRE@',
                 'return MID@NOFIRE@']
        head = '\n'.join('    ' + line for line in body)
        cut = head.index('    mask = ')
        strengths_tuple = '(' + ''.join(f'r{r}, ' for r in range(len(self.rules))) + ')'
        recorded = head[:cut] + f'    LAST[0] = {strengths_tuple}\n' + head[cut:]
        source = '\n'.join([
            f'def evaluate({args}):',
            head.replace('@FIRE@', '').replace('@NOFIRE@', ''),
            f'def evaluate_detailed({args}):',
            head.replace('@FIRE@', ', True').replace('@NOFIRE@', ', False'),
            f'def levels({args}):',
            head[:cut] + f'    return {levels_tuple}',
            f'def rule_strengths({args}):',
            head[:cut] + f'    return {strengths_tuple}',
            f'def evaluate_recording({args}):',
            recorded.replace('@FIRE@', '').replace('@NOFIRE@', ''),
            f'def evaluate_detailed_recording({args}):',
            recorded.replace('@FIRE@', ', True').replace('@NOFIRE@', ', False'),
        ])
        exec(compile(source, f'<fuzzy system {self.name}>', 'exec'), ns)  # noqa: S102
        self._source = source
        return (ns['evaluate'], ns['evaluate_detailed'], ns['levels'],  # type: ignore
                ns['rule_strengths'],
                (ns['evaluate_recording'], ns['evaluate_detailed_recording']))
