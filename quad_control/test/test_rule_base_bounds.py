"""
The per-cell dV/dt bound of certify (quad_control.fuzzy.interval_bounds, bound_cells).

Answers known by hand:

* One rule that always fires with full strength and a rectangle output set on [0.01, 0.03]:
  U = 0.02 everywhere, so with c = -100, g = e + c U = e - 2 < 0 on the whole region
  (e <= 1.5): dV/dt = e_dot g is proven <= 0 for e_dot >= 0 and proven > 0 for e_dot < 0,
  half the area each, nothing undecided.
* Four rules with complementary triangles on e and rectangle output sets of one width: the
  exact centroid is linear, U = -p e, so g = e (1 - c p). With c p = 2, g = -e: dV/dt <= 0
  where e e_dot >= 0, > 0 where e e_dot < 0; only cells touching e = 0 (where g = 0) stay
  undecided, and they shrink with the depth.
* A rule that fires only for e_dot >= 0.5: on a cell that straddles 0.5 some points fire no
  rule, and the engine's default (the middle of the output universe) must be in the bound.
* The paper's rule base and ours from rest: no cell proven > 0; the undecided cells are those
  near e_dot = 0 (paper: its e_dot sets vanish there, so the lower levels are 0; and beyond
  e = 1.45, where g = e + c U tends to 0 as e_dot -> 0) or next
  to e = 0 (from rest: g = 0 on e = 0).
Plus soundness: for random cells, the engine's U and dV/dt at sampled points lie in the bound.
"""

import random

import pytest
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.fuzzy.engine import FuzzySystem, Variable
from quad_control.fuzzy.interval_bounds import membership_range, SystemBounds
from quad_control.fuzzy.membership import make_membership
from quad_control.fuzzy.rules import Rule
from quad_control.rule_base_certificate import (bound_cells, CERTIFIED, certify_axis,
                                                classify_cell, plant_gains, UNDECIDED,
                                                VIOLATED)
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle

GAINS = plant_gains(load_vehicle(default_vehicle_file()))
PAPER = default_fuzzy_file()
FROM_REST = PAPER.replace('fuzzy_lyapunov.yaml', 'fuzzy_lyapunov_from_rest.yaml')


def trap(a, b, c, d):
    return make_membership('trapmf', {'a': a, 'b': b, 'c': c, 'd': d})


def tri(a, b, c):
    return make_membership('trimf', {'a': a, 'b': b, 'c': c})


def rule(consequent, **clauses):
    return Rule(tuple(clauses.items()), 'and', consequent)


ANY = trap(-1.0, -1.0, 1.0, 1.0)


def constant_system():
    """U = 0.02 everywhere (one rule, strength 1, a rectangle on [0.01, 0.03])."""
    return FuzzySystem('constant', [Variable('e', (-1.0, 1.0), {'any': ANY}),
                                    Variable('e_dot', (-1.0, 1.0), {'any': ANY})],
                       Variable('u', (-0.1, 0.1), {'r': trap(0.01, 0.01, 0.03, 0.03)}),
                       [rule('r', e='any', e_dot='any')])


def linear_system(p=0.05):
    """U = -p e on [-1, 1] (complementary triangles, rectangles of one width 0.01)."""
    sets = {'near_neg': tri(-1.0, 0.0, 0.0), 'far_neg': tri(-1.0, -1.0, 0.0),
            'near_pos': tri(0.0, 0.0, 1.0), 'far_pos': tri(0.0, 1.0, 1.0)}
    w = 0.005
    out = {'hold': trap(-w, -w, w, w), 'push_neg': trap(-p - w, -p - w, -p + w, -p + w),
           'push_pos': trap(p - w, p - w, p + w, p + w)}
    return FuzzySystem('linear', [Variable('e', (-1.0, 1.0), sets),
                                  Variable('e_dot', (-1.0, 1.0), {'any': ANY})],
                       Variable('u', (-0.1, 0.1), out),
                       [rule('hold', e='near_neg', e_dot='any'),
                        rule('push_pos', e='far_neg', e_dot='any'),
                        rule('hold', e='near_pos', e_dot='any'),
                        rule('push_neg', e='far_pos', e_dot='any')])


def test_membership_ranges_are_exact_for_every_kind():
    """Sampled values fall in the range and reach both ends (endpoints + breakpoints)."""
    shapes = [trap(-0.5, -0.2, 0.1, 0.4), trap(0.0, 0.0, 0.3, 0.3), tri(-0.3, 0.1, 0.2),
              make_membership('gaussmf', {'mean': 0.1, 'sigma': 0.2}),
              make_membership('zmf', {'a': -0.4, 'b': 0.3}),
              make_membership('smf', {'a': -0.2, 'b': 0.5})]
    rng = random.Random(3)
    for mf in shapes:
        for _ in range(100):
            x0 = rng.uniform(-0.8, 0.8)
            x1 = x0 + rng.choice([1.0, 0.2, 0.01]) * rng.random()
            found = membership_range(mf, x0, x1)
            points = sorted({x0, x1, *(b for b in mf.breakpoints() if x0 <= b <= x1),
                             *(x0 + (x1 - x0) * k / 400 for k in range(401))})
            values = [mf(x) for x in points]
            assert found.lo <= min(values) and max(values) <= found.hi
            assert found.lo == pytest.approx(min(values), abs=3e-12)
            assert found.hi == pytest.approx(max(values), abs=0.02)  # limits at jumps
            assert found.positive == (min(values) > 0.0) or min(values) > 0.0
    # an open end excludes the jump: trapmf(0, 0, ...) is 1 at 0, 0 left of it
    assert membership_range(trap(0.0, 0.0, 1.0, 1.0), -0.5, 0.0, open_high=True).hi == 0.0
    assert membership_range(trap(0.0, 0.0, 1.0, 1.0), -0.5, 0.0).hi == 1.0


def test_constant_output_half_proven_decreasing_half_proven_increasing():
    """U = 0.02, c = -100: g = e - 2 < 0: proven <= 0 for e_dot >= 0, > 0 for e_dot < 0."""
    system = constant_system()
    lo, hi = SystemBounds(system).output_range(((-1.2, 0.7), (-0.3, 0.9)))
    assert lo == pytest.approx(0.02, abs=1e-9) and hi == pytest.approx(0.02, abs=1e-9)
    cert = bound_cells(system, -100.0, cells=8, depth=4)
    for part in (cert.inside, cert.outside):
        assert part[CERTIFIED] == pytest.approx(0.5) and part[VIOLATED] == pytest.approx(0.5)
        assert part[UNDECIDED] == 0.0
    for e0, e1, d0, d1, status in cert.cells:
        assert status == (CERTIFIED if d0 >= 0.0 else VIOLATED)


def test_linear_output_certified_where_e_e_dot_is_positive():
    """U = -p e, c p = 2: g = -e; proven <= 0 iff e e_dot >= 0; undecided only at e = 0."""
    p = 0.05
    system = linear_system(p)
    for e in (-0.7, -0.2, 0.3, 0.9):
        assert system.evaluate(e, 0.4) == pytest.approx(-p * e, abs=1e-12)
    c = 2.0 / p
    cert = bound_cells(system, c, cells=8, beyond=0.0, depth=8)
    for e0, e1, d0, d1, status in cert.cells:
        if status == CERTIFIED:
            assert (e0 >= 0.0 and d0 >= 0.0) or (e1 <= 0.0 and d1 <= 0.0)
        elif status == VIOLATED:
            assert (e1 <= 0.0 and d0 >= 0.0) or (e0 >= 0.0 and d1 <= 0.0)
        else:                              # g = 0 on e = 0; e1 = 2 e0 is the margin
            assert e0 <= 0.0 <= e1 or (e1 - e0) >= 0.5 * min(abs(e0), abs(e1))
    assert cert.inside[CERTIFIED] + cert.inside[UNDECIDED] >= 0.5 - 1e-12
    assert 0.0 < cert.inside[UNDECIDED] < 0.05
    deeper = bound_cells(system, c, cells=8, beyond=0.0, depth=10)
    assert deeper.inside[UNDECIDED] < cert.inside[UNDECIDED]


def test_cells_where_no_rule_may_fire_include_the_default():
    """Only e_dot >= 0.5 fires a rule: a cell straddling 0.5 holds the default 0 too."""
    system = FuzzySystem('gate', [Variable('e', (-1.0, 1.0), {'any': ANY}),
                                  Variable('e_dot', (-1.0, 1.0),
                                           {'fast': trap(0.5, 0.5, 1.0, 1.0)})],
                         Variable('u', (-0.1, 0.1), {'r': trap(0.05, 0.05, 0.07, 0.07)}),
                         [rule('r', e='any', e_dot='fast')])
    assert system.evaluate(0.0, 0.45) == 0.0 and system.evaluate(0.0, 0.55) == pytest.approx(0.06)
    bounds = SystemBounds(system)
    lo, hi = bounds.output_range(((-0.1, 0.1), (0.4, 0.6)))
    assert lo <= 0.0 and hi >= 0.06
    lo, hi = bounds.output_range(((-0.1, 0.1), (0.6, 0.8)))
    assert lo == pytest.approx(0.06, abs=1e-9) and hi == pytest.approx(0.06, abs=1e-9)
    # the open end at 0.5 (the gate is 1 there, 0 left of it) keeps only the default
    lo, hi = bounds.output_range(((-0.1, 0.1), (0.3, 0.5)), ((False, False), (False, True)))
    assert lo == hi == 0.0


@pytest.mark.parametrize('path,axis,touching,depth,certified', [
    (PAPER, 'roll', 'either', 6, 0.98), (PAPER, 'yaw', None, 4, 0.88),
    (FROM_REST, 'roll', 'e', 6, 0.97), (FROM_REST, 'yaw', 'e', 4, 0.95)])
def test_the_paper_and_from_rest_rule_bases(path, axis, touching, depth, certified):
    """No cell proven > 0; most of the area proven <= 0; undecided cells where expected."""
    system = load_fuzzy_controller_file(path)[axis]
    cert = bound_cells(system, GAINS[axis], depth=depth)
    assert cert.inside[VIOLATED] == 0.0 and cert.outside[VIOLATED] == 0.0
    assert cert.inside[CERTIFIED] >= certified
    for e0, e1, d0, d1, status in cert.cells:
        near_e = min(abs(e0), abs(e1)) < 0.05 or e0 <= 0.0 <= e1
        if status == UNDECIDED and touching == 'either':
            assert min(abs(d0), abs(d1)) < 0.05 or near_e
        if status == UNDECIDED and touching == 'e':
            assert near_e


def test_bounds_hold_at_sampled_points():
    """For random cells, the engine's U and dV/dt at random points lie in the cell's bound."""
    rng = random.Random(7)
    systems = [(load_fuzzy_controller_file(PAPER)[a], GAINS[a]) for a in ('roll', 'yaw')]
    systems.append((load_fuzzy_controller_file(FROM_REST)['roll'], GAINS['roll']))
    systems.append((linear_system(), 40.0))
    for system, c in systems:
        bounds = SystemBounds(system)
        for _ in range(150):
            e0, d0 = rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3)
            e1 = e0 + rng.choice([0.5, 0.05, 0.002]) * rng.random()
            d1 = d0 + rng.choice([0.5, 0.05, 0.002]) * rng.random()
            lo, hi = bounds.output_range(((e0, e1), (d0, d1)))
            if d0 < 0.0 < d1:
                d0 = 0.0
            status = classify_cell(bounds, c, e0, e1, d0, d1)
            for _ in range(12):
                e, d = rng.uniform(e0, e1), rng.uniform(d0, d1)
                u = system.evaluate(e, d)
                assert lo <= u <= hi or d0 == 0.0
                rate = d * (e + c * u)
                if status == CERTIFIED:
                    assert rate <= 1e-12
                elif status == VIOLATED and d != 0.0:
                    assert rate > 0.0


def test_memoised_centroid_ranges_are_the_computed_ones():
    """Cells that share a level vector share one centroid range, equal to a fresh computation."""
    system = load_fuzzy_controller_file(PAPER)['yaw']
    bounds = SystemBounds(system)
    rng = random.Random(11)
    calls = 0
    for _ in range(40):
        e0, d0 = rng.uniform(-1.3, 1.3), rng.choice([rng.uniform(-1.3, 1.3), 0.9, -0.9])
        for width in (0.05, 0.002):      # cells on the flat parts repeat a level vector
            box = ((e0, e0 + width), (d0, d0 + width))
            low, high, fires = bounds.levels(box)
            found = bounds.output_range(box)
            calls += 1
            assert found == bounds.output._centroid_range(low, high, not fires)
            assert bounds.output.centroid_range(low, high, not fires) is found
    assert 0 < len(bounds.output._ranges) < calls


def test_certify_axis_carries_the_bound_in_text_and_json():
    """certify_axis adds the bound for a FuzzySystem; plain functions get none."""
    cert = certify_axis(linear_system(), 40.0, cells=20, bound_depth=3, bound_grid=8)
    data = cert.as_dict()['cell_bounds']
    assert data['inside_area_fraction'][VIOLATED] > 0.4
    assert 'exact' in data['where_exact'] and not data['proven_decreasing_on_universe']
    from quad_control.rule_base_certificate import evaluate_function, format_text
    assert 'cell bounds' in format_text({'roll': cert})
    plain = certify_axis(evaluate_function(lambda e, d: 0.0, [(-1, 1), (-1, 1)]), 1.0, cells=10)
    assert plain.bound is None and plain.as_dict()['cell_bounds'] is None
    from quad_control.cli.certify import main
    for option in (['--bound-depth', '25'], ['--bound-grid', '0']):
        with pytest.raises(SystemExit) as raised:
            main(option)
        assert raised.value.code == 2
