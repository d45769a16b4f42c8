"""
The certify core (quad_control.rule_base_certificate) on rule bases whose answers are known.

By hand, with V = (e^2 + e_dot^2)/2 and dV/dt = e_dot (e + c U):

* U = -(e + e_dot)/k: dV/dt = e e_dot (1 - c/k) - (c/k) e_dot^2, <= 0 everywhere only for
  c = k; then only the origin is invariant (U(e, 0) = -e/k != 0); outside the universes the
  clipped U no longer cancels e, so dV/dt > 0 there.
* U = -e_dot/k: dV/dt = e_dot (e - c e_dot / k) > 0 near e_dot = 0 with e e_dot > 0 for any c:
  no c works, and every (e, 0) is an equilibrium.
* U = 0: dV/dt = e e_dot, positive on half the plane (quadrants 1 and 3).
* The paper's rule base: no rule fires at e_dot = 0 (erratum 6), so U(e, 0) = 0: every (e, 0)
  is an equilibrium and LaSalle gives no asymptotic stability. At e = 1, 1 + c U <= 0 needs
  |c| >= 1 / |U| >= 1 / max|U|, so the c-range cannot reach below 1 / 0.1 (roll) or
  1 / 0.08 (yaw).
"""

import json
from pathlib import Path

import pytest
from quad_control.cli.certify import main
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.rule_base_certificate import (certify_axis, certify_controller,
                                                evaluate_function, format_text, plant_gains,
                                                write_sign_map)
from quad_msgs_util.vehicle_parameters import load_vehicle

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
VEHICLE = load_vehicle(str(OS4))
UNIT = [(-1.0, 1.0), (-1.0, 1.0)]
K = 2.0


def test_proportional_rule_base_is_certified_exactly_at_its_gain():
    """U = -(e + e_dot)/k: c-range ~ {k}; asymptotically stable; fails beyond the universes."""
    cert = certify_axis(evaluate_function(lambda e, d: -(e + d) / K, UNIT), K)
    low, high = cert.gain_range
    assert low <= K <= high and high - low < 0.005 * K
    assert cert.decreasing and cert.asymptotic
    assert not cert.equilibria and not cert.orbit_radii
    assert cert.outside.positive_points > 0
    off = certify_axis(evaluate_function(lambda e, d: -(e + d) / K, UNIT), 1.5 * K)
    assert not off.decreasing and off.gain_scale is None


def test_pure_damping_has_no_gain_and_a_line_of_equilibria():
    """U = -e_dot/k: no c; (e, 0) equilibria over the whole universe; positives in Q1 and Q3."""
    cert = certify_axis(evaluate_function(lambda e, d: -d / K, UNIT), K)
    assert cert.gain_range is None
    assert not cert.decreasing and not cert.asymptotic
    step = 2.0 / 120
    assert cert.equilibria == [(-1.0, pytest.approx(-step)), (pytest.approx(step), 1.0)]
    assert set(cert.inside.boxes) == {'e>0,e_dot>0', 'e<0,e_dot<0'}


def test_no_control_is_positive_on_half_the_plane():
    """U = 0: dV/dt = e e_dot > 0 on the first and third quadrants."""
    cert = certify_axis(evaluate_function(lambda e, d: 0.0, UNIT), K)
    assert cert.inside.positive_area_fraction == pytest.approx(0.5, abs=0.01)
    assert cert.inside.max_positive == pytest.approx(1.0)
    assert cert.gain_range is None
    e, d = cert.gain_range_blocked_at
    assert e * d > 0


def test_the_paper_rule_base(tmp_path):
    """Decreasing at the OS4's gains, not asymptotic (no rule at e_dot = 0), bounded margin."""
    systems = load_fuzzy_controller_file(default_fuzzy_file())
    certs = certify_controller(systems, VEHICLE, cells=60, bound_depth=2)
    gains = plant_gains(VEHICLE)
    assert gains['yaw'] == pytest.approx(-1.0 / VEHICLE.inertia_zz)
    for axis, cert in certs.items():
        assert cert.plant_gain == gains[axis]
        assert cert.equilibria == [(-1.0, pytest.approx(-1.0 / 30)), (pytest.approx(1.0 / 30),
                                                                      1.0)]
        assert not cert.asymptotic
        assert cert.decreasing                     # measured at 60 and 120 cells per universe
        assert cert.gain_scale is not None
    assert certs['roll'].gain_range[0] > 1.0 / 0.1
    assert certs['yaw'].gain_range[1] < -1.0 / 0.08
    text = format_text(certs, 'paper', 'os4')
    assert 'not asymptotically stable' in text and 'equilibrium' in text
    data = json.loads(json.dumps({k: c.as_dict() for k, c in certs.items()}))
    assert data['roll']['gain_range'][1] is None           # no upper bound: inf -> null
    figure = write_sign_map(certs, str(tmp_path / 'sign.png'))
    assert Path(figure).stat().st_size > 10_000


def test_bad_inputs_are_one_line_errors(tmp_path, capsys):
    """A 3-input system, a zero gain, a bad file: clear errors; the CLI exits 2."""
    class ThreeInputs:
        input_ranges = ((-1.0, 1.0),) * 3

        def evaluate(self, *inputs):
            return 0.0
    with pytest.raises(ValueError, match='inputs'):
        certify_axis(ThreeInputs(), 1.0)
    with pytest.raises(ValueError, match='plant gain'):
        certify_axis(evaluate_function(lambda e, d: 0.0, UNIT), 0.0)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('systems: [1, 2]\n')
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('certify: ') and err.count('\n') == 1
    out = tmp_path / 'cert.json'
    assert main(['--cells', '20', '--bound-depth', '1', '--json', str(out)]) == 0
    assert set(json.loads(out.read_text())['axes']) == {'roll', 'pitch', 'yaw'}


def test_full_plant_evidence_is_set_beside_the_check(tmp_path, capsys):
    """Measured dV/dt fractions per axis, in the text and the JSON; --scenario flies one."""
    from quad_control.rule_base_certificate import full_plant_evidence
    evidence = full_plant_evidence([(1.0, -1.0, 0.0), (2.0, 0.5, -3.0), (-1.0, -1.0, -1.0),
                                    (0.0, 0.0, 0.0)], 'four')
    assert evidence.positive_fraction == (0.5, 0.25, 0.0)
    assert evidence.max_positive_rate == (2.0, 0.5, 0.0)
    scenario = tmp_path / 'short.yaml'
    scenario.write_text('controller: fuzzy\nduration: 0.2\ntrajectory: {preset: paper}\n')
    out = tmp_path / 'cert.json'
    assert main(['--cells', '20', '--no-bounds', '--scenario', str(scenario), '--json',
                 str(out)]) == 0
    assert 'full plant (short, 100 updates)' in capsys.readouterr().out
    assert json.loads(out.read_text())['full_plant']['updates'] == 100
    # A missing scenario is exit 2 (the per-cell bound, which main computes first, is skipped:
    # it has no part in this claim and would cost most of this file's time).
    assert main(['--cells', '20', '--no-bounds', '--scenario', str(tmp_path / 'none.yaml')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('certify: ') and 'none.yaml' in err and err.count('\n') == 1
