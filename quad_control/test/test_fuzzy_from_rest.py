"""
Our rule base that moves from rest (config/fuzzy_lyapunov_from_rest.yaml), against the paper's.

Partial model (certify core) and full plant in-process (closed_loop), OS4 at 500 Hz.
"""

import math
import os

import numpy as np
import pytest
from quad_control.attitude_controller import AttitudeController
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.rule_base_certificate import certify_controller, plant_gains
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import load_scenario
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.simulation import Simulation

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FROM_REST = os.path.join(REPO, 'quad_control', 'config', 'fuzzy_lyapunov_from_rest.yaml')
SCENARIOS = os.path.join(REPO, 'scenarios')


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle(default_vehicle_file())


def test_the_paper_file_stays_the_default():
    assert os.path.basename(default_fuzzy_file()) == 'fuzzy_lyapunov.yaml'


def test_partial_model_certificate(vehicle):
    """dV/dt <= 0 everywhere evaluated, no equilibrium but the origin; the paper's has a line."""
    # Grid claims only: the per-cell bound (bound_depth) has no part in any assertion here;
    # it is tested on both rule bases in test_rule_base_bounds.py.
    ours = certify_controller(load_fuzzy_controller_file(FROM_REST), vehicle, cells=60,
                              bound_depth=None)
    paper = certify_controller(load_fuzzy_controller_file(default_fuzzy_file()), vehicle,
                               cells=60, bound_depth=None)
    assert all(cert.bound is None for cert in (*ours.values(), *paper.values()))
    for axis in ('roll', 'pitch', 'yaw'):
        cert = ours[axis]
        assert cert.decreasing and cert.outside.positive_points == 0, axis
        assert cert.asymptotic and not cert.equilibria, axis
        low, high = cert.gain_scale                    # the inertia may halve or grow 1.5x
        assert low < 0.66 and high == pytest.approx(2.0, abs=0.01), axis
        assert paper[axis].decreasing and paper[axis].equilibria, axis   # stable, not asymptotic


def test_push_and_brake_are_exactly_linear(vehicle):
    """Toward the setpoint c U = -0.5 e; away within 0.02 rad c U = -c Ub e / 0.02, Ub 0.05 N."""
    systems = load_fuzzy_controller_file(FROM_REST)
    gains = plant_gains(vehicle)
    brake = {'roll': 0.05, 'pitch': 0.05, 'yaw': 0.065}
    for axis, system in systems.items():
        c = gains[axis]
        sign = math.copysign(1.0, c)
        u0 = 0.0163 if axis != 'yaw' else 0.0065
        for e in np.linspace(0.01, 1.0, 34):
            for e_dot in (-0.9, -0.2, -1e-9):           # moving toward (e > 0, e_dot < 0)
                assert system.evaluate(e, e_dot) == pytest.approx(-sign * u0 * e, abs=1e-15)
                assert system.evaluate(-e, -e_dot) == pytest.approx(sign * u0 * e, abs=1e-15)
            for e_dot in (1e-9, 0.3):                   # moving away
                expected = -sign * brake[axis] * min(e / 0.02, 1.0)
                assert system.evaluate(e, e_dot) == pytest.approx(expected, abs=1e-15)
            assert c * system.evaluate(e, 0.0) < 0.0    # at rest: toward the setpoint
            _, fired = system.evaluate_detailed(e, 0.0)
            assert fired
        assert system.evaluate(0.0, 0.0) == 0.0


def _fly(scenario_name, fuzzy_file, duration):
    scenario = load_scenario(os.path.join(SCENARIOS, scenario_name))
    simulation = Simulation(load_vehicle(scenario.vehicle_file), scenario.mode,
                            scenario.physics_step, scenario.initial_attitude)
    controller = AttitudeController(load_vehicle(scenario.controller_vehicle_file), 'fuzzy',
                                    fuzzy_file=fuzzy_file or scenario.fuzzy_file)
    log = run_closed_loop(simulation, controller, scenario.references(), duration,
                          scenario.control_period)
    t = np.array([p.time for p in log.plant])
    angles = np.array([(p.roll, p.pitch, p.yaw) for p in log.plant])
    refs = np.array([(r.roll, r.pitch, r.yaw) for r in log.references])
    return scenario, t, angles, refs


def test_twenty_degree_step_from_rest_settles():
    """The 2 % band is entered within 10 s and never left; the paper's rules never move."""
    scenario, t, angles, _ = _fly('paper_roll_step_fuzzy_from_rest.yaml', None, 12.0)
    assert scenario.fuzzy_file == FROM_REST
    roll = np.degrees(angles[:, 0])
    outside = np.nonzero(np.abs(roll - 20.0) > 0.4)[0]
    settled = t[outside[-1] + 1]
    assert settled < 10.0 and outside[-1] + 1 < len(t) - 500   # and in the band for >= 1 s
    assert settled == pytest.approx(4.36, abs=0.3)              # docs/CONTROLLERS.md
    assert np.abs(np.degrees(angles[:, 1:])).max() < 0.5        # pitch, yaw stay level
    _, _, paper, _ = _fly('paper_roll_step_fuzzy.yaml', None, 2.0)
    assert np.abs(paper).max() == 0.0


def test_paper_tracking_no_worse_than_the_paper_rule_base():
    """Roll RMS error after 5 s (first 20 s of the task) at most that of the paper rule base."""
    rms = {}
    for name, fuzzy_file in (('ours', None), ('paper', default_fuzzy_file())):
        _, t, angles, refs = _fly('paper_tracking_fuzzy_from_rest.yaml', fuzzy_file, 20.0)
        error = np.degrees(angles - refs)[t >= 5.0]
        rms[name] = np.sqrt((error ** 2).mean(axis=0))
    assert rms['ours'][0] <= rms['paper'][0]
    assert rms['ours'][0] < 0.5 * rms['paper'][0] and rms['ours'][1] < rms['paper'][1]
