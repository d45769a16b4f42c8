"""
Tests of the Mamdani engine, the exact centroid and the paper's fuzzy system file.

scikit-fuzzy (test requirement, pinned in constraints.txt) is the independent reference.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
import pickle
import random

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from quad_control.fuzzy import (default_fuzzy_file, FuzzySystem, FuzzySystemError, gaussmf,
                                load_fuzzy_controller_file, load_fuzzy_systems,
                                parse_fuzzy_systems, smf, trapmf, trimf, zmf)
from quad_control.fuzzy.centroid import ExactCentroid
from quad_control.fuzzy.membership import (Gaussian, make_membership, SShape, Trapezoid,
                                           Triangle, ZShape)
import skfuzzy as fuzz
from skfuzzy import control as skctrl
import yaml

PAPER_FILE = Path(__file__).resolve().parents[2] / 'quad_control' / 'config' / \
    'fuzzy_lyapunov.yaml'
_PAPER = load_fuzzy_controller_file(PAPER_FILE)


@pytest.fixture(scope='module')
def systems() -> dict[str, FuzzySystem]:
    return _PAPER


@pytest.fixture()
def paper_data() -> dict:
    """Give the paper's file as plain data, YAML aliases broken (edits stay local)."""
    with open(PAPER_FILE, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    data['systems'] = {k: copy.deepcopy(v) for k, v in data['systems'].items()}
    return data


# ---------------------------------------------------------------------------------------------
# Membership functions

def test_trapmf_known_points() -> None:
    assert trapmf(-2.0, -1.0, 0.0, 1.0, 2.0) == 0.0
    assert trapmf(-0.5, -1.0, 0.0, 1.0, 2.0) == pytest.approx(0.5)
    assert trapmf(0.5, -1.0, 0.0, 1.0, 2.0) == 1.0
    assert trapmf(1.75, -1.0, 0.0, 1.0, 2.0) == pytest.approx(0.25)
    assert trapmf(2.0, -1.0, 0.0, 1.0, 2.0) == 0.0
    assert trapmf(-1.0, -1.0, 0.0, 1.0, 2.0) == 0.0


def test_trapmf_degenerate_shoulders() -> None:
    # Paper's e 'negative': a == b == -1 -> value 1 at x == a.
    neg = Trapezoid(-1.0, -1.0, -0.75, 0.0)
    assert neg(-1.0) == 1.0 == trapmf(-1.0, -1.0, -1.0, -0.75, 0.0)
    assert neg(-1.0 - 1e-12) == 0.0
    assert neg(-0.375) == pytest.approx(0.5)
    assert neg(0.0) == 0.0
    pos = Trapezoid(0.0, 0.75, 1.0, 1.0)
    assert pos(1.0) == 1.0 == trapmf(1.0, 0.0, 0.75, 1.0, 1.0)
    assert pos(1.0 + 1e-12) == 0.0
    assert pos(0.0) == 0.0
    assert pos(0.375) == pytest.approx(0.5)
    assert trimf(0.25, 0.0, 0.5, 1.0) == pytest.approx(0.5)
    assert Triangle(0.0, 0.0, 1.0)(0.0) == 1.0


def test_gaussmf_has_the_square_and_half_width() -> None:
    assert gaussmf(0.3, 0.3, 0.1) == 1.0
    assert gaussmf(0.4, 0.3, 0.1) == pytest.approx(math.exp(-0.5))
    assert gaussmf(0.1, 0.3, 0.1) == pytest.approx(math.exp(-2.0))
    assert Gaussian(0.0, 0.025)(0.025) == pytest.approx(math.exp(-0.5))


def test_zmf_and_smf_known_points() -> None:
    assert zmf(-0.2, -0.1, 0.0) == 1.0
    assert zmf(-0.1, -0.1, 0.0) == 1.0
    assert zmf(-0.075, -0.1, 0.0) == pytest.approx(1.0 - 2.0 * 0.25 ** 2)
    assert zmf(-0.05, -0.1, 0.0) == pytest.approx(0.5)
    assert zmf(-0.025, -0.1, 0.0) == pytest.approx(2.0 * 0.25 ** 2)
    assert zmf(0.0, -0.1, 0.0) == 0.0
    # Erratum 4: S is 1 (not 0) for x >= b.
    assert smf(0.1, 0.0, 0.1) == 1.0
    assert smf(0.5, 0.0, 0.1) == 1.0
    assert smf(0.0, 0.0, 0.1) == 0.0
    assert smf(0.025, 0.0, 0.1) == pytest.approx(2.0 * 0.25 ** 2)
    assert smf(0.05, 0.0, 0.1) == pytest.approx(0.5)
    assert smf(0.075, 0.0, 0.1) == pytest.approx(1.0 - 2.0 * 0.25 ** 2)
    assert SShape(0.0, 0.1)(0.075) == pytest.approx(smf(0.075, 0.0, 0.1))
    assert ZShape(-0.1, 0.0)(-0.025) == pytest.approx(zmf(-0.025, -0.1, 0.0))


@pytest.mark.parametrize('kind, params', [
    ('trapmf', {'a': -1.0, 'b': -1.0, 'c': -0.75, 'd': 0.0}),
    ('trapmf', {'a': -0.3, 'b': 0.1, 'c': 0.2, 'd': 0.2}),
    ('trimf', {'a': -0.5, 'b': 0.1, 'c': 0.7}),
    ('gaussmf', {'mean': 0.1, 'sigma': 0.2}),
    ('zmf', {'a': -0.4, 'b': 0.3}),
    ('smf', {'a': -0.2, 'b': 0.6}),
])
def test_memberships_match_scikit_fuzzy(kind: str, params: dict) -> None:
    x = np.linspace(-1.0, 1.0, 4001)
    ref = {'trapmf': lambda: fuzz.trapmf(x, [params[k] for k in 'abcd']),
           'trimf': lambda: fuzz.trimf(x, [params[k] for k in 'abc']),
           'gaussmf': lambda: fuzz.gaussmf(x, params['mean'], params['sigma']),
           'zmf': lambda: fuzz.zmf(x, params['a'], params['b']),
           'smf': lambda: fuzz.smf(x, params['a'], params['b'])}[kind]()
    mf = make_membership(kind, params)
    ours = np.array([mf(v) for v in x])
    assert np.max(np.abs(ours - ref)) < 1e-12


@pytest.mark.parametrize('mf', [Trapezoid(-1.0, -0.5, 0.2, 0.9), Trapezoid(-1.0, -1.0, 0.0, 0.5),
                                Gaussian(0.2, 0.3), ZShape(-0.5, 0.4), SShape(-0.3, 0.1)],
                         ids=repr)
def test_segment_primitives_integrate_the_formula(mf) -> None:
    """Antiderivative differences equal a fine Simpson quadrature of mu and y*mu per piece."""
    for seg in mf.segments:
        x0, x1 = max(seg.x0, -2.0), min(seg.x1, 2.0)
        y = np.linspace(x0, x1, 20001)
        v = np.array([seg.value(t) for t in y])
        w = np.ones_like(y)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        h = (x1 - x0) / (len(y) - 1) / 3.0
        (f0, m0), (f1, m1) = seg.primitives(x0), seg.primitives(x1)
        assert f1 - f0 == pytest.approx(h * np.sum(w * v), abs=1e-12)
        assert m1 - m0 == pytest.approx(h * np.sum(w * v * y), abs=1e-12)
        if seg.inverse is not None:
            for mid in (0.3 * x0 + 0.7 * x1, 0.5 * (x0 + x1), 0.9 * x0 + 0.1 * x1):
                level = seg.value(mid)
                assert seg.inverse(level) == pytest.approx(mid, abs=1e-9)
                x, f, m = seg.cut(level)
                assert x == pytest.approx(mid, abs=1e-9)
                assert (f, m) == pytest.approx(seg.primitives(x), rel=1e-12, abs=1e-15)


def _dense_samples(sets, lo, hi, n=200001):
    """Each set's membership at n points of [lo, hi], one scalar call per point."""
    y = np.linspace(lo, hi, n)
    return y, [np.array([mf(v) for v in y]) for mf in sets]


def _dense_centroid(samples, levels):
    """Trapezoid-rule centroid of max_k min(levels[k], mu_k) on the sampled memberships."""
    y, memberships = samples
    agg = np.zeros_like(y)
    for mu, h in zip(memberships, levels):
        agg = np.maximum(agg, np.minimum(h, mu))
    return float(np.trapezoid(agg * y, y) / np.trapezoid(agg, y))


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_exact_centroid_matches_dense_integration_for_generic_sets(seed: int) -> None:
    """Overlapping, nested and degenerate sets, including ones sticking out of the universe."""
    sets = [Trapezoid(-1.5, -1.5, -0.3, 0.2), Triangle(-0.5, 0.0, 0.5), Gaussian(0.3, 0.2),
            Gaussian(0.35, 0.05), SShape(0.4, 1.3)]
    exact = ExactCentroid(sets, -1.0, 1.0)
    rng = random.Random(seed)
    samples = _dense_samples(sets, -1.0, 1.0, n=40001)     # the sets do not change: once
    for _ in range(3):
        levels = [rng.choice([0.0, rng.random(), 1.0]) for _ in sets]
        levels[rng.randrange(len(sets))] = rng.random()
        ref = _dense_centroid(samples, levels)
        assert exact.centroid(levels) == pytest.approx(ref, abs=2e-8)


def test_engine_with_many_output_sets_uses_lazy_terms() -> None:
    """More than 6 output sets: terms built on demand; still the exact centroid."""
    n = 8
    centres = np.linspace(-1.0, 1.0, n)
    in_sets = {f's{k}': {'type': 'trimf', 'a': float(c - 0.3), 'b': float(c),
                         'c': float(c + 0.3)} for k, c in enumerate(centres)}
    out_sets = {f'o{k}': ({'type': 'gaussmf', 'mean': float(c), 'sigma': 0.15} if k % 2 else
                          {'type': 'trapmf', 'a': float(c - 0.4), 'b': float(c - 0.1),
                           'c': float(c), 'd': float(c + 0.2)})
                for k, c in enumerate(centres)}
    data = {'systems': {'s': {
        'inputs': {'x': {'universe': [-1.0, 1.0], 'sets': in_sets}},
        'output': {'name': 'y', 'universe': [-1.0, 1.0], 'sets': out_sets},
        'rules': [f'if x is s{k} then y is o{(3 * k) % n}' for k in range(n)]}}}
    fs = parse_fuzzy_systems(data)['s']
    assert fs.centroid.table is None
    samples = _dense_samples(list(fs.output.sets.values()), -1.0, 1.0, n=40001)
    for x in (-0.95, -0.4, 0.05, 0.33, 0.8):
        levels = list(fs.clip_levels(x).values())
        assert sum(h > 0.0 for h in levels) >= 2
        assert fs.evaluate(x) == pytest.approx(_dense_centroid(samples, levels), abs=2e-8)


# ---------------------------------------------------------------------------------------------
# The paper's system file

def test_file_holds_table_1_with_errata(systems) -> None:
    roll, yaw = systems['roll'], systems['yaw']
    assert roll.input_names == ('e', 'e_dot') == yaw.input_names
    assert roll.output_range == (-0.1, 0.1)
    assert yaw.output_range == (-0.08, 0.08)
    e, e_dot = roll.inputs
    assert e.universe == (-1.0, 1.0) == e_dot.universe
    assert e.sets['negative'].params == {'a': -1.0, 'b': -1.0, 'c': -0.75, 'd': 0.0}
    assert e.sets['zero'].params == {'mean': 0.0, 'sigma': 0.025}
    assert e.sets['positive'].params == {'a': 0.0, 'b': 0.75, 'c': 1.0, 'd': 1.0}
    assert list(e_dot.sets) == ['negative', 'positive']
    out = roll.output.sets
    assert (out['negative'].kind, out['negative'].params) == ('zmf', {'a': -0.1, 'b': 0.0})
    assert out['zero'].params == {'mean': 0.0, 'sigma': 0.005}
    assert (out['positive'].kind, out['positive'].params) == ('smf', {'a': 0.0, 'b': 0.1})
    ysets = yaw.output.sets
    assert ysets['negative_big'].params == {'a': -0.08, 'b': -0.05}
    assert ysets['negative_small'].params == {'mean': -0.03125, 'sigma': 0.01}
    assert ysets['zero'].params == {'mean': 0.0, 'sigma': 0.025}
    assert ysets['positive_small'].params == {'mean': 0.03125, 'sigma': 0.01}
    assert ysets['positive_big'].params == {'a': 0.05, 'b': 0.08}
    r1 = roll.rules[0]
    assert r1.antecedents == (('e_dot', 'positive'), ('e', 'positive'))
    assert r1.consequent == 'negative'
    assert [r.consequent for r in yaw.rules] == [
        'positive_big', 'positive_small', 'zero', 'zero', 'negative_small', 'negative_big']


def test_pitch_equals_roll(systems) -> None:
    rng = random.Random(7)
    for _ in range(200):
        e, d = rng.uniform(-1, 1), rng.uniform(-1, 1)
        assert systems['pitch'].evaluate(e, d) == systems['roll'].evaluate(e, d)


def test_default_file_is_the_paper_file() -> None:
    """Source tree or installed share copy: same content either way."""
    found = Path(default_fuzzy_file())
    assert found.name == 'fuzzy_lyapunov.yaml'
    assert found.read_bytes() == PAPER_FILE.read_bytes()


# ---------------------------------------------------------------------------------------------
# Engine behaviour

def test_no_rule_fires_at_zero_rate_returns_midpoint(systems) -> None:
    for name in ('roll', 'pitch', 'yaw'):
        fs = systems[name]
        for e in (-1.0, -0.3, 0.0, 0.02, 0.9):
            assert fs.evaluate_detailed(e, 0.0) == (0.0, False)
            assert fs.evaluate(e, 0.0) == 0.0
            assert fs.evaluate_detailed(e, 1e-6)[1] is True


def test_no_rule_fires_midpoint_of_asymmetric_universe() -> None:
    data = {'systems': {'s': {
        'inputs': {'x': {'universe': [0.0, 1.0],
                         'sets': {'hi': {'type': 'trapmf', 'a': 0.5, 'b': 1.0, 'c': 1.0,
                                         'd': 1.0}}}},
        'output': {'name': 'y', 'universe': [2.0, 6.0],
                   'sets': {'big': {'type': 'smf', 'a': 4.0, 'b': 6.0}}},
        'rules': ['if x is hi then y is big']}}}
    fs = parse_fuzzy_systems(data)['s']
    assert fs.evaluate_detailed(0.2) == (4.0, False)
    value, fired = fs.evaluate_detailed(1.0)
    assert fired and 5.0 < value < 6.0


def test_or_rules_take_the_max() -> None:
    data = {'systems': {'s': {
        'inputs': {'a': {'universe': [-1.0, 1.0],
                         'sets': {'p': {'type': 'trimf', 'a': -1.0, 'b': 1.0, 'c': 1.0}}},
                   'b': {'universe': [-1.0, 1.0],
                         'sets': {'p': {'type': 'trimf', 'a': -1.0, 'b': 1.0, 'c': 1.0}}}},
        'output': {'name': 'y', 'universe': [-1.0, 1.0],
                   'sets': {'mid': {'type': 'trimf', 'a': -0.5, 'b': 0.0, 'c': 0.5},
                            'top': {'type': 'smf', 'a': 0.5, 'b': 1.0}}},
        'rules': ['if a is p or b is p then y is mid', 'IF a is p AND b is p THEN y is top']}}}
    fs = parse_fuzzy_systems(data)['s']
    levels = fs.clip_levels(0.0, 0.5)       # memberships 0.5 and 0.75
    assert levels == {'mid': pytest.approx(0.75), 'top': pytest.approx(0.5)}
    only_mid = fs.clip_levels(-1.0, 0.0)
    assert only_mid == {'mid': pytest.approx(0.5), 'top': 0.0}
    assert fs.evaluate(-1.0, 0.0) == pytest.approx(0.0, abs=1e-15)   # symmetric clipped triangle


def test_compiled_levels_equal_the_membership_closures(systems) -> None:
    """The generated hot path (inlined memberships, min/max) matches the plain definitions."""
    rng = random.Random(11)
    special = [-1.0, -0.75, -0.5, 0.0, 0.75, 1.0, 1e-300, -1e-300]
    for name in ('roll', 'yaw'):
        fs = systems[name]
        e_sets, d_sets = fs.inputs[0].sets, fs.inputs[1].sets
        for k in range(400):
            e = special[k] if k < len(special) else rng.uniform(-1.0, 1.0)
            d = special[-1 - k % len(special)] if k % 3 == 0 else rng.uniform(-1.0, 1.0)
            expected = dict.fromkeys(fs.output_set_names, 0.0)
            for rule in fs.rules:
                mu = [(e_sets if i == 'e' else d_sets)[st](e if i == 'e' else d)
                      for i, st in rule.antecedents]
                expected[rule.consequent] = max(expected[rule.consequent], min(mu))
            assert fs.clip_levels(e, d) == expected


def test_inputs_are_clipped_and_nan_refused(systems) -> None:
    roll = systems['roll']
    assert roll.evaluate(5.0, 7.0) == roll.evaluate(1.0, 1.0)
    assert roll.evaluate(-math.inf, -3.0) == roll.evaluate(-1.0, -1.0)
    with pytest.raises(ValueError, match='NaN'):
        roll.evaluate(math.nan, 0.1)
    with pytest.raises(TypeError):
        roll.evaluate(0.1)


def test_systems_pickle_and_copy(systems) -> None:
    """Compiled closures are rebuilt from the description (multiprocessing, deepcopy)."""
    clone = pickle.loads(pickle.dumps(systems['yaw']))
    twin = copy.deepcopy(systems['roll'])
    for e, d in ((0.3, 0.2), (-0.7, 0.05), (0.01, -0.9)):
        assert clone.evaluate(e, d) == systems['yaw'].evaluate(e, d)
        assert twin.evaluate_detailed(e, d) == systems['roll'].evaluate_detailed(e, d)


def test_surface_layout(systems) -> None:
    roll = systems['roll']
    xs, ys = [-0.5, 0.0, 0.5], [-0.2, 0.3]
    surf = roll.surface(xs, ys)
    assert len(surf) == 2 and all(len(row) == 3 for row in surf)
    assert surf[1][2] == roll.evaluate(0.5, 0.3)
    assert surf[0][0] == roll.evaluate(-0.5, -0.2)


def test_odd_symmetry_on_grid(systems) -> None:
    grid = np.linspace(-1.0, 1.0, 41)
    for name in ('roll', 'yaw'):
        fs = systems[name]
        lo, hi = fs.output_range
        for e in grid:
            for d in grid:
                u, mirrored = fs.evaluate(e, d), fs.evaluate(-e, -d)
                assert abs(u + mirrored) <= 1e-12 * (hi - lo), (name, e, d)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_odd_symmetry_and_range_random(e: float, d: float) -> None:
    fs = _PAPER['yaw'] if abs(e) > abs(d) else _PAPER['roll']
    lo, hi = fs.output_range
    u = fs.evaluate(e, d)
    assert lo <= u <= hi
    assert abs(u + fs.evaluate(-e, -d)) <= 1e-12 * (hi - lo)


def test_sign_follows_the_lyapunov_rule_intent(systems) -> None:
    """Angular acceleration (+U1, +U2, -U3) opposes the error when e_dot and e agree (R1, R2)."""
    accel_sign = {'roll': 1.0, 'pitch': 1.0, 'yaw': -1.0}
    grid = np.linspace(0.0, 1.0, 26)
    for name, s in accel_sign.items():
        fs = systems[name]
        for e in grid:
            for d in grid[1:]:
                assert s * fs.evaluate(e, d) < 0.0, (name, e, d)      # e_dot > 0, e >= 0
                assert s * fs.evaluate(-e, -d) > 0.0, (name, e, d)    # e_dot < 0, e <= 0
    assert systems['roll'].evaluate(0.5, 0.5) < 0.0                   # paper's R1 literally
    assert systems['yaw'].evaluate(0.5, 0.5) > 0.0                    # R13: U3 positive big


# ---------------------------------------------------------------------------------------------
# Validation: one line, names file and key path and what is allowed

def _set(data: dict, path: str, value) -> None:
    keys = path.split('.')
    node = data
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if isinstance(node, list):
        node[int(keys[-1])] = value
    elif value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value


_DELETE = object()


@pytest.mark.parametrize('path, value, key, allowed', [
    ('systems.roll.inputs.e.sets.zero.sigma', 0.0,
     'systems.roll.inputs.e.sets.zero.sigma', 'must be > 0'),
    ('systems.yaw.output.sets.zero.sigma', -0.1,
     'systems.yaw.output.sets.zero.sigma', 'must be > 0'),
    ('systems.roll.inputs.e.sets.positive.b', -0.5,
     'systems.roll.inputs.e.sets.positive.b', 'must be >= a'),
    ('systems.roll.inputs.e.sets.positive.d', 0.5,
     'systems.roll.inputs.e.sets.positive.d', 'must be >= c'),
    ('systems.roll.output.sets.negative.b', -0.2,
     'systems.roll.output.sets.negative.b', 'must be > a'),
    ('systems.roll.output.universe', [0.1, -0.1], 'systems.roll.output.universe', 'lo < hi'),
    ('systems.yaw.inputs.e_dot.universe', [1.0, 1.0],
     'systems.yaw.inputs.e_dot.universe', 'lo < hi'),
    ('systems.roll.output.universe', [0.0], 'systems.roll.output.universe', '[lo, hi]'),
    ('systems.roll.inputs.e.sets.zero.mean', 'zero', 'systems.roll.inputs.e.sets.zero.mean',
     'finite number'),
    ('systems.roll.inputs.e.sets.zero.mean', float('nan'),
     'systems.roll.inputs.e.sets.zero.mean', 'finite number'),
    ('systems.roll.inputs.e.sets.zero.type', 'bellmf', 'systems.roll.inputs.e.sets.zero.type',
     'must be one of trapmf, trimf, gaussmf, zmf, smf'),
    ('systems.roll.inputs.e.sets.zero.width', 1.0, 'systems.roll.inputs.e.sets.zero.width',
     'unknown key; allowed: type, mean, sigma'),
    ('systems.roll.inputs.e.sets.zero.sigma', _DELETE,
     'systems.roll.inputs.e.sets.zero.sigma', 'is required'),
    ('systems.roll.rules.0', 'if e_dot is positive and e is postive then u is negative',
     'systems.roll.rules[0]', "unknown set 'postive' of input 'e'; allowed: negative, zero"),
    ('systems.yaw.rules.2', 'if e_dot is positive and e is negative then u is zero_big',
     'systems.yaw.rules[2]', "unknown set 'zero_big' of output 'u'"),
    ('systems.roll.rules.1', 'if rate is positive then u is negative',
     'systems.roll.rules[1]', "unknown input 'rate'; allowed: e, e_dot"),
    ('systems.roll.rules.1', 'if e is positive then v is negative',
     'systems.roll.rules[1]', "unknown output 'v'; allowed: u"),
    ('systems.roll.rules.1', 'if e is positive and e_dot is zero or e is negative then u is zero',
     'systems.roll.rules[1]', 'unknown set'),
    ('systems.roll.rules.1', 'if e is positive and e_dot is positive or e is zero then u is zero',
     'systems.roll.rules[1]', "input 'e' appears twice"),
    ('systems.roll.rules.1', 'e is positive then u is zero', 'systems.roll.rules[1]',
     "must have the form 'if <input> is <set>"),
    ('systems.roll.rules', [], 'systems.roll.rules', 'non-empty list'),
    ('systems.roll.inputs.e.sets.zero.mean', 5.0, 'systems.roll.inputs.e.sets.zero',
     'non-zero somewhere inside the universe'),
    ('systems.roll.inputs.e.sets', {'if': {'type': 'smf', 'a': 0.0, 'b': 1.0}},
     'systems.roll.inputs.e.sets.if', 'must be an identifier'),
    ('systems.roll.output.name', 'e', 'systems.roll.output.name',
     'must differ from the input names'),
    ('systems.roll.gain', 2.0, 'systems.roll.gain', 'unknown key; allowed: inputs, output'),
    ('systems.roll.output', [1, 2], 'systems.roll.output', 'must be a mapping with keys name'),
    ('systems.roll.output.name', _DELETE, 'systems.roll.output.name', 'is required'),
    ('version', 2, 'version', 'must be 1'),
])
def test_validation_errors_name_the_key(tmp_path, paper_data, path, value, key,
                                        allowed) -> None:
    _set(paper_data, path, value)
    bad = tmp_path / 'bad_fuzzy.yaml'
    bad.write_text(yaml.safe_dump(paper_data, sort_keys=False), encoding='utf-8')
    with pytest.raises(FuzzySystemError) as info:
        load_fuzzy_controller_file(bad)
    message = str(info.value)
    assert '\n' not in message
    assert message.startswith(f'{bad}: {key}: ')
    assert allowed in message
    assert isinstance(info.value, ValueError)


def test_mixed_connectives_are_refused(tmp_path, paper_data) -> None:
    paper_data['systems']['roll']['rules'][0] = \
        'if e_dot is positive and e is positive or e is zero then u is negative'
    bad = tmp_path / 'mixed.yaml'
    bad.write_text(yaml.safe_dump(paper_data), encoding='utf-8')
    with pytest.raises(FuzzySystemError, match=r'rules\[0\]: .*appears twice|mixes'):
        load_fuzzy_systems(bad)
    paper_data['systems']['roll']['inputs']['x'] = paper_data['systems']['roll']['inputs']['e']
    paper_data['systems']['roll']['rules'][0] = \
        'if e_dot is positive and e is positive or x is zero then u is negative'
    bad.write_text(yaml.safe_dump(paper_data), encoding='utf-8')
    with pytest.raises(FuzzySystemError, match=r"rules\[0\]: mixes 'and' and 'or'"):
        load_fuzzy_systems(bad)


def test_controller_file_needs_roll_pitch_yaw_with_e_e_dot(tmp_path, paper_data) -> None:
    del paper_data['systems']['yaw']
    bad = tmp_path / 'two.yaml'
    bad.write_text(yaml.safe_dump(paper_data), encoding='utf-8')
    assert set(load_fuzzy_systems(bad)) == {'roll', 'pitch'}
    with pytest.raises(FuzzySystemError, match=r'two.yaml: systems: .*\(missing yaw\)'):
        load_fuzzy_controller_file(bad)
    text = PAPER_FILE.read_text(encoding='utf-8').replace(
        'e: *error_input\n      e_dot: *rate_input', 'e_dot: *rate_input\n      e: *error_input')
    swapped = tmp_path / 'swapped.yaml'
    swapped.write_text(text, encoding='utf-8')
    with pytest.raises(FuzzySystemError,
                       match=r'systems.yaw.inputs: must be exactly e, e_dot in this order'):
        load_fuzzy_controller_file(swapped)


def test_yaml_problems_are_one_line(tmp_path) -> None:
    dup = tmp_path / 'dup.yaml'
    dup.write_text(PAPER_FILE.read_text(encoding='utf-8') + '\nsystems: {}\n', encoding='utf-8')
    with pytest.raises(FuzzySystemError, match=r'dup.yaml: line \d+ column \d+: invalid YAML '
                                               r"\(duplicate key 'systems'"):
        load_fuzzy_systems(dup)
    broken = tmp_path / 'broken.yaml'
    broken.write_text('systems: [roll\n  pitch: {\n', encoding='utf-8')
    with pytest.raises(FuzzySystemError) as info:
        load_fuzzy_systems(broken)
    assert '\n' not in str(info.value) and 'invalid YAML' in str(info.value)
    with pytest.raises(FuzzySystemError, match='cannot be read'):
        load_fuzzy_systems(tmp_path / 'missing.yaml')
    scalar = tmp_path / 'scalar.yaml'
    scalar.write_text('42\n', encoding='utf-8')
    with pytest.raises(FuzzySystemError, match=r'scalar.yaml: <document>: must be a mapping'):
        load_fuzzy_systems(scalar)


# ---------------------------------------------------------------------------------------------
# Cross-check with scikit-fuzzy

N_IN, N_OUT = 2001, 20001   # 20001 output points: converged to ~1e-8 of the range (see below)


def _sk_mf(mf, x: np.ndarray) -> np.ndarray:
    p = mf.params
    return {'trapmf': lambda: fuzz.trapmf(x, [p['a'], p['b'], p['c'], p['d']]),
            'gaussmf': lambda: fuzz.gaussmf(x, p['mean'], p['sigma']),
            'zmf': lambda: fuzz.zmf(x, p['a'], p['b']),
            'smf': lambda: fuzz.smf(x, p['a'], p['b'])}[mf.kind]()


def _sk_simulation(fs: FuzzySystem) -> skctrl.ControlSystemSimulation:
    """Build the same system in scikit-fuzzy's control module (once, then reused)."""
    ants = {}
    for v in fs.inputs:
        u = np.linspace(*v.universe, N_IN)   # holds every grid point of the test exactly
        ants[v.name] = skctrl.Antecedent(u, v.name)
        for k, mf in v.sets.items():
            ants[v.name][k] = _sk_mf(mf, u)
    y = np.linspace(*fs.output_range, N_OUT)
    cons = skctrl.Consequent(y, fs.output_name, defuzzify_method='centroid')
    for k, mf in fs.output.sets.items():
        cons[k] = _sk_mf(mf, y)
    rules = []
    for rule in fs.rules:
        first, *rest = (ants[i][s] for i, s in rule.antecedents)
        for term in rest:
            first = first & term
        rules.append(skctrl.Rule(first, cons[rule.consequent]))
    return skctrl.ControlSystemSimulation(skctrl.ControlSystem(rules), cache=False)


def _sk_control(sim, fs: FuzzySystem, e: float, d: float):
    sim.input['e'] = e
    sim.input['e_dot'] = d
    try:
        sim.compute()
    except (ValueError, AssertionError):   # no rule fired: scikit-fuzzy has no answer
        return None
    return sim.output.get(fs.output_name)


def _sk_grid(fs: FuzzySystem, es: np.ndarray, ds: np.ndarray, n_out: int = N_OUT
             ) -> np.ndarray:
    """
    Whole-grid scikit-fuzzy reference, vectorised: the control module's steps.

    Fuzzification by skfuzzy.interp_membership on the antecedent universes, min for AND, max
    over rules, min implication, max aggregation over a 20001-point output universe, and the
    centroid that is exact for the piecewise-linear set (skfuzzy.defuzzify.centroid's formula,
    vectorised). NaN where the aggregate is empty (no answer).
    """
    ee, dd = np.meshgrid(es, ds)
    values = {'e': ee.ravel(), 'e_dot': dd.ravel()}
    memb = {}
    for v in fs.inputs:
        u = np.linspace(*v.universe, N_IN)
        for k, mf in v.sets.items():
            memb[(v.name, k)] = fuzz.interp_membership(u, _sk_mf(mf, u), values[v.name])
    levels = {k: np.zeros(ee.size) for k in fs.output.sets}
    for rule in fs.rules:
        strength = np.ones(ee.size)
        for clause in rule.antecedents:
            strength = np.fmin(strength, memb[clause])
        levels[rule.consequent] = np.fmax(levels[rule.consequent], strength)
    # Grid points with the same clip levels have the same aggregate: compute each distinct
    # level vector once (the 101x101 grids have 2461 (roll), 4841 (yaw); the same numbers but
    # for the last bit of the BLAS dot products, 1e-16 against a tolerance of 1e-9).
    names = list(fs.output.sets)
    distinct, back = np.unique(np.stack([levels[k] for k in names], axis=1), axis=0,
                               return_inverse=True)
    levels = dict(zip(names, distinct.T))
    y = np.linspace(*fs.output_range, n_out)
    mfs = {k: _sk_mf(mf, y) for k, mf in fs.output.sets.items()}
    # skfuzzy's centroid sums exact trapezoid areas and moments of the piecewise-linear set;
    # regrouped by node that is a dot product with fixed weights (same numbers, BLAS speed).
    dx = np.diff(y)
    w_area = np.zeros_like(y)
    w_area[:-1] += 0.5 * dx
    w_area[1:] += 0.5 * dx
    w_moment = np.zeros_like(y)
    w_moment[:-1] += dx * (2.0 * y[:-1] + y[1:]) / 6.0
    w_moment[1:] += dx * (y[:-1] + 2.0 * y[1:]) / 6.0
    size = len(distinct)
    out = np.empty(size)
    rows = 512
    agg = np.empty((rows, y.size))
    tmp = np.empty((rows, y.size))
    for start in range(0, size, rows):
        n = min(rows, size - start)
        a, t = agg[:n], tmp[:n]
        a.fill(0.0)
        for k, mf in mfs.items():
            if not levels[k][start:start + n].any():
                continue                  # min(0, mu) = 0 adds nothing to the max
            np.fmin(levels[k][start:start + n, None], mf[None, :], out=t)
            np.fmax(a, t, out=a)
        area, moment = a @ w_area, a @ w_moment
        with np.errstate(invalid='ignore', divide='ignore'):
            out[start:start + n] = np.where(area > 0.0, moment / area, np.nan)
    return out[back.ravel()].reshape(ee.shape)


# scikit-fuzzy 0.5 itself calls np.maximum with a positional out argument (numpy 2 warns).
@pytest.mark.filterwarnings('ignore:Passing more than 2 positional:DeprecationWarning')
@pytest.mark.parametrize('name', ['roll', 'yaw'])
def test_agrees_with_scikit_fuzzy_on_101x101_grid(systems, name: str) -> None:
    fs = systems[name]
    lo, hi = fs.output_range
    tol = 1e-6 * (hi - lo)
    grid = np.linspace(-1.0, 1.0, 101)            # includes e = 0 and e_dot = 0 exactly
    ours = np.array([[fs.evaluate_detailed(e, d) for e in grid] for d in grid], dtype=object)
    value = np.array([[v for v, _ in row] for row in ours], dtype=float)
    fired = np.array([[f for _, f in row] for row in ours], dtype=bool)

    ref = _sk_grid(fs, grid, grid)
    answered = ~np.isnan(ref)
    assert np.array_equal(answered, fired)
    assert np.array_equal(~answered, np.broadcast_to((grid == 0.0)[:, None], ref.shape))
    assert answered.sum() == 101 * 100
    assert np.max(np.abs(value[answered] - ref[answered])) <= tol
    assert np.all(value[~answered] == 0.0)

    # The control module itself on every 10th grid line (121 points incl. the e_dot = 0 row):
    # same answers as the vectorised reference, and no answer exactly where no rule fires.
    sim = _sk_simulation(fs)
    for i in range(0, 101, 10):
        for j in range(0, 101, 10):
            got = _sk_control(sim, fs, float(grid[j]), float(grid[i]))
            if got is None:
                assert not fired[i, j]
                continue
            assert fired[i, j]
            assert abs(got - value[i, j]) <= tol
            assert abs(got - ref[i, j]) <= 1e-2 * tol


def test_scikit_fuzzy_reference_has_converged(systems) -> None:
    """Refining the reference output universe 4x changes it by far less than the tolerance."""
    fs = systems['yaw']
    pts = np.array([-0.62, -0.04, 0.02, 0.5])
    coarse = _sk_grid(fs, pts, pts)
    fine = _sk_grid(fs, pts, pts, n_out=4 * (N_OUT - 1) + 1)
    ours = np.array([[fs.evaluate(e, d) for e in pts] for d in pts])
    lo, hi = fs.output_range
    assert np.max(np.abs(coarse - fine)) < 1e-7 * (hi - lo)
    # Second-order convergence towards the exact value: the finer grid is closer.
    assert np.max(np.abs(fine - ours)) < np.max(np.abs(coarse - ours))
