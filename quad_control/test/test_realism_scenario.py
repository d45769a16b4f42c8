"""
A scenario file's ``realism:`` section (issue #14): validated at load, flown in-process, passed on.

- the example scenarios load; every model off by default; a bad key, an IMU rate that is not
  the control rate, a fault between two physics steps or Mahony in free flight is one line
  naming the file and the key;
- the in-process loop follows the plant node's lockstep rule with an IMU delay: the controller
  answers each measured state (stamped with its measurement time) as it leaves the delay
  line; the same seed gives the same log, and realism off is today's loop exactly;
- the DDS runs get the same models as plant parameters (the scenario runner's
  ``plant_parameters``), which read back to the scenario's config.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from quad_control.attitude_controller import AttitudeController
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import load_scenario, scenario_from_mapping, ScenarioError
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.realism import RealismConfig
from quad_plant.realism.parameters import realism_from_parameters
from quad_plant.simulation import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / 'scenarios'
BASE = {'duration': 1.0, 'setpoint_deg': [10.0, 0.0, 0.0], 'controller': 'pid'}


def scenario(**extra: object):
    return scenario_from_mapping({**BASE, **extra}, 'test.yaml')


def fly(sc) -> tuple[Simulation, object]:
    vehicle = load_vehicle(sc.vehicle_file)
    sim = Simulation(vehicle, sc.mode, sc.physics_step, sc.initial_attitude,
                     realism=sc.realism, imu_rate=sc.control_rate)
    controller = AttitudeController(vehicle, sc.controller, sc.gains)
    return sim, run_closed_loop(sim, controller, sc.references(), sc.duration,
                                sc.control_period)


def test_example_scenarios_load() -> None:
    step = load_scenario(str(SCENARIOS / 'realism_roll_step_pid.yaml'))
    assert step.realism.battery.enabled and step.realism.faults[0].scale == 0.8
    assert step.realism.imu.delay == 0.002 and step.realism.wind.enabled
    rest = load_scenario(str(SCENARIOS / 'realism_imu_at_rest.yaml'))
    assert rest.realism.imu.noisy and not rest.realism.battery.enabled
    assert scenario().realism == RealismConfig()


@pytest.mark.parametrize('realism, message', [
    ({'imu': {'gyro_noise': 1.0}}, "test.yaml: realism.imu: unknown key 'gyro_noise'"),
    ({'imu': {'delay': 0.0005}}, 'test.yaml: realism.imu.delay = 0.0005 s: must be a whole'),
    ({'faults': [{'kind': 'dead', 'motor': 2, 'start': 1.0005}]},
     'test.yaml: realism.faults[0].start = 1.0005 s: must be a whole number'),
    ({'battery': {'cells': 0}}, 'test.yaml: realism.battery.cells = 0: must be an integer'),
])
def test_bad_realism_is_one_line_naming_file_and_key(realism: dict, message: str) -> None:
    with pytest.raises(ScenarioError) as raised:
        scenario(realism=realism)
    assert str(raised.value).startswith(message) and '\n' not in str(raised.value)
    with pytest.raises(ScenarioError, match='test.yaml: realism.orientation.estimator = '
                       'mahony: allowed in attitude mode only'):
        scenario(mode='free_flight', realism={'orientation': {'estimator': 'mahony'}})


def test_imu_update_rate_is_the_control_rate() -> None:
    assert scenario(realism={'imu': {'update_rate': 250.0}}).control_rate == 250.0
    with pytest.raises(ScenarioError, match='^test.yaml: realism.imu.update_rate: 250 Hz must '
                       'equal control_rate 500 Hz'):
        scenario(control_rate=500.0, realism={'imu': {'update_rate': 250.0}})


def test_in_process_loop_answers_the_delayed_samples() -> None:
    realism = {'seed': 4, 'imu': {'gyroscope_noise_density': 3.4e-4, 'delay': 0.004},
               'battery': {'enabled': True},
               'faults': [{'kind': 'efficiency', 'motor': 2, 'start': 0.5, 'scale': 0.8}]}
    sc = scenario(realism=realism)
    sim, log = fly(sc)
    # released 4 ms after measurement, one per 2 ms control period, up to the duration
    assert [p.time_ns for p in log.plant[:3]] == [0, 2_000_000, 4_000_000]
    assert sim.time_ns == 1_000_000_000 and len(log.plant) == 498
    assert log.imu_variances[1] == pytest.approx(3.4e-4 ** 2 / 0.002)
    assert abs(math.degrees(log.plant[-1].roll) - 10.0) < 10.0  # the fault at 0.5 s: +8 deg
    again = fly(scenario(realism=realism))[1]
    assert again.plant == log.plant and again.outputs == log.outputs
    # realism off: today's loop, bit for bit
    off, plain = fly(scenario())[1], fly(scenario(realism={}))[1]
    assert off.plant == plain.plant and len(off.plant) == 500


def test_dds_runs_get_the_models_as_plant_parameters() -> None:
    from quad_control.simulation.scenario_runner import plant_parameters
    sc = load_scenario(str(SCENARIOS / 'realism_roll_step_pid.yaml'))
    parameters = plant_parameters(sc, lockstep=True)
    assert parameters['realism.battery.enabled'] is True
    assert realism_from_parameters(parameters) == sc.realism
    assert not any(name.startswith('realism.') for name in plant_parameters(
        scenario(), lockstep=True))
