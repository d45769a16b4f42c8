"""Per-rule firing strengths of the fuzzy engine and the 'no rule fired' detector."""

import math
import os
import pickle
import random

import pytest
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.fuzzy.idle_rules import IdleRuleDetector
from quad_control.laws.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FROM_REST = os.path.join(REPO, 'quad_control', 'config', 'fuzzy_lyapunov_from_rest.yaml')


@pytest.fixture(scope='module', params=['paper', 'from_rest'])
def systems(request):
    return load_fuzzy_controller_file(default_fuzzy_file() if request.param == 'paper'
                                      else FROM_REST)


def _points(n=400, seed=3):
    rng = random.Random(seed)
    return [(rng.uniform(-1.3, 1.3), 0.0 if rng.random() < 0.1 else rng.uniform(-1.3, 1.3))
            for _ in range(n)]


def _expected(system, e, e_dot):
    x = {'e': min(max(e, -1.0), 1.0), 'e_dot': min(max(e_dot, -1.0), 1.0)}
    sets = {v.name: v.sets for v in system.inputs}
    out = []
    for rule in system.rules:
        mu = [sets[a][s](x[a]) for a, s in rule.antecedents]
        out.append(min(mu) if rule.connective == 'and' else max(mu))
    return tuple(out)


def test_rule_strengths_are_the_rules_min_of_memberships(systems):
    for system in systems.values():
        for e, d in _points():
            assert system.rule_strengths(e, d) == _expected(system, e, d)


def test_recording_keeps_outputs_bit_identical_and_the_strengths_of_the_last_call(systems):
    for system in systems.values():
        plain = [(system.evaluate(*p), system.evaluate_detailed(*p)) for p in _points()]
        assert system.last_strengths is None and not system.recording
        system.record_strengths(True)
        try:
            for p, (y, detailed) in zip(_points(), plain):
                assert system.evaluate(*p) == y
                assert system.last_strengths == system.rule_strengths(*p)
                assert system.evaluate_detailed(*p) == detailed
                assert system.last_strengths == system.rule_strengths(*p)
                assert (max(system.last_strengths) > 0.0) == detailed[1]   # fired
            clone = pickle.loads(pickle.dumps(system))      # rebuilt, not recording
            assert not clone.recording and clone.evaluate(0.3, 0.2) == system.evaluate(0.3, 0.2)
        finally:
            system.record_strengths(False)
        assert system.last_strengths is None
        assert system.evaluate is system._plain[0]


def test_paper_rules_are_silent_at_rest_and_ours_are_not():
    paper = load_fuzzy_controller_file(default_fuzzy_file())
    ours = load_fuzzy_controller_file(FROM_REST)
    for e in (-0.5, -0.05, 0.05, 0.5):
        assert max(paper['roll'].rule_strengths(e, 0.0)) == 0.0
        assert max(ours['roll'].rule_strengths(e, 0.0)) > 0.0


def _feed(detector, samples):
    events = []
    for t, error, strength, active in samples:
        events += detector.update(t, (error, 0.0, 0.0), (strength, 1.0, 1.0), active)
    return events


def test_detector_starts_once_after_the_hold_time_and_clears_when_a_rule_fires():
    detector = IdleRuleDetector()
    big = math.radians(10.0)
    dt = 0.002
    samples = [(k * dt, big, 0.0, True) for k in range(1000)]           # 0 .. 1.998 s
    events = _feed(detector, samples)
    assert [(e.kind, e.axis) for e in events] == [('started', 'roll')]
    assert events[0].time == pytest.approx(1.0) and events[0].since == 0.0
    assert events[0].level == 'WARN' and 'fuzzy_lyapunov_from_rest.yaml' in events[0].message
    assert '10.0 deg' in events[0].message and '\n' not in events[0].message
    assert detector.warning_axes == ('roll',)
    events = _feed(detector, [(2.0, big, 0.3, True)])
    assert [(e.kind, e.level) for e in events] == [('cleared', 'OK')]
    assert 'a rule fires again' in events[0].message and detector.warning_axes == ()


@pytest.mark.parametrize('case, expect', [
    ('small error', []),                 # 1.9 deg is below the 2 deg threshold
    ('inactive', []),                    # another law is active
    ('interrupted', []),                 # a rule fires once every 0.9 s: timer restarts
    ('just enough', ['started']),
])
def test_detector_conditions(case, expect):
    detector = IdleRuleDetector()
    dt = 0.01
    samples = []
    for k in range(150):                  # 1.5 s
        t = k * dt
        error = math.radians(1.9 if case == 'small error' else -5.0)
        strength = 0.2 if case == 'interrupted' and k % 90 == 89 else 0.0
        samples.append((t, error, strength, case != 'inactive'))
    if case == 'just enough':
        samples = samples[:101]           # up to t = 1.00 s exactly
    assert [e.kind for e in _feed(detector, samples)] == expect


def test_detector_clears_on_error_inside_threshold_law_switch_and_reset():
    big = math.radians(-8.0)
    for tail, why in [((1.5, math.radians(1.0), 0.0, True), 'error back within'),
                      ((1.5, big, 0.0, False), 'no longer active'),
                      ((0.1, big, 0.0, True), 'time went backwards')]:
        detector = IdleRuleDetector()
        assert [e.kind for e in _feed(detector, [(0.0, big, 0.0, True),
                                                 (1.2, big, 0.0, True)])] == ['started']
        events = _feed(detector, [tail])
        assert [e.kind for e in events] == ['cleared'] and why in events[0].message
    with pytest.raises(ValueError, match='need 3 errors'):
        IdleRuleDetector().update(0.0, (0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='hold_time'):
        IdleRuleDetector(hold_time=-1.0)


@pytest.mark.parametrize('fuzzy_file, warns', [(None, True), (FROM_REST, False)])
def test_the_law_at_rest_with_a_new_setpoint(fuzzy_file, warns):
    """As the node would wire it: the law's errors and its systems' recorded strengths."""
    law = FuzzyLyapunovLaw(load_vehicle(default_vehicle_file()), fuzzy_file=fuzzy_file)
    systems = (law.roll_system, law.pitch_system, law.yaw_system)
    for system in systems:
        system.record_strengths(True)
    detector = IdleRuleDetector()
    reference = AttitudeReference(roll=math.radians(10.0))
    events = []
    try:
        for k in range(600):                      # 1.2 s at 500 Hz, vehicle held at rest
            t = k * 0.002
            state = AttitudeState(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            law.torques(state, reference)
            errors, _ = law.errors(state, reference)
            strengths = [max(s.last_strengths) for s in systems]
            events += detector.update(t, errors, strengths)
    finally:
        for system in systems:
            system.record_strengths(False)
    assert [(e.kind, e.axis) for e in events] == ([('started', 'roll')] if warns else [])
