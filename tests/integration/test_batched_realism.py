"""
The batched closed loop with the realism models equals the scalar loop, vehicle by vehicle.

Each vehicle has its own realism config and vehicle index; its scalar twin is
``Simulation(..., realism=config, imu_rate=control rate, vehicle_index=k)`` flown by
``run_closed_loop`` (which follows the plant node's lockstep rule for the IMU pipeline). The
plant and realism models are bit-identical (quad_plant/test/test_realism_batched.py); the laws
call numpy's SIMD transcendentals, which round some results one unit in the last place away
from libm's (docs/BATCHED.md), so the loops are compared to 1e-9 rad and 1e-9 V, as the
closed loops without realism (tests/integration/test_batched_core.py); measured over 3 s:
1e-15 rad, 4e-15 V. In a subprocess with numpy's AVX-512 loops off they are bit-identical,
the Mahony estimate included (the last test).
"""

from __future__ import annotations

from dataclasses import replace
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from quad_control.attitude_controller import AttitudeController
from quad_control.batched.lyapunov import BatchedLyapunovLaw
from quad_control.batched.reference import BatchedReference
from quad_control.reference import ReferenceGenerator
from quad_control.simulation.batched_closed_loop import (BatchedClosedLoop,
                                                         closed_loop_from_scenarios)
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import load_scenario
from quad_msgs_util.attitude_math import euler_from_quaternion
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.batched_dynamics import BatchedSimulation
from quad_plant.disturbance import DisturbanceSchedule
from quad_plant.realism import realism_from_mapping
from quad_plant.simulation import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / 'scenarios'
OS4 = load_vehicle(default_vehicle_file())
NOISE = {'gyroscope_noise_density': 3.4e-4, 'gyroscope_random_walk': 3.9e-5,
         'gyroscope_turn_on_bias_sigma': 8.7e-3, 'accelerometer_noise_density': 4.0e-3,
         'accelerometer_random_walk': 6.0e-3, 'accelerometer_turn_on_bias_sigma': 0.196}
DRAG = {'body': [5.0e-3, 5.0e-3, 1.0e-2], 'rotor': [1.19e-4, 2.32e-4], 'rotor_height': 0.02}
WIND = {'enabled': True, 'speed_20ft': 7.7, 'direction': 0.4}
RECORDED = ('angles', 'measured_angles', 'rotor_speeds', 'voltages')


def config(**sections):
    return realism_from_mapping(sections)


def scalar_loop(vehicle, realism, index, attitude, setpoint, gains, duration, law='lyapunov',
                pulses=(), law_parameters=None, references=None):
    """One vehicle's scalar run: what the batched loop records (K, rows), final state."""
    sim = Simulation(vehicle, 'attitude', 1e-3, attitude, realism=realism, imu_rate=500.0,
                     vehicle_index=index)
    sim.disturbances = DisturbanceSchedule(list(pulses))
    controller = AttitudeController(vehicle, law, gains, law_parameters=law_parameters)
    if references is None:
        references = ReferenceGenerator()
        references.set_setpoint(*setpoint)
    log = run_closed_loop(sim, controller, references, duration, 0.002)
    return {
        # the truth at each measured state's instant (the attitude topic of its bag)
        'angles': np.array([[s.roll, s.pitch, s.yaw] for s in log.plant]),
        # what the law saw: the measured orientation (the truth without the IMU pipeline)
        'measured_angles': np.array([euler_from_quaternion(*s.orientation) for s in log.plant]),
        'rotor_speeds': np.array([s.rotor_speeds for s in log.plant]),
        'voltages': np.array([o.voltages for o in log.outputs])}, np.array(sim.state)


def batched_loop(cases, configs, indices, duration):
    vehicles = [c['vehicle'] for c in cases]
    plant = BatchedSimulation(vehicles, 'attitude', 1e-3, [c['attitude'] for c in cases],
                              realism=configs, imu_rate=500.0, vehicle_indices=indices)
    reference = BatchedReference(np.array([c['setpoint'] for c in cases]).T,
                                 [None] * len(cases))
    law = BatchedLyapunovLaw(vehicles, [c['gains'] for c in cases])
    loop = BatchedClosedLoop(plant, vehicles, law, reference, 0.002)
    log = loop.run(duration, record=RECORDED)
    return log, plant


def cases(count):
    rng = np.random.default_rng(17)
    out = []
    for k in range(count):
        vehicle = replace(OS4, inertia_xx=OS4.inertia_xx * rng.uniform(0.8, 1.2),
                          inertia_yy=OS4.inertia_yy * rng.uniform(0.8, 1.2))
        out.append({'vehicle': vehicle, 'attitude': tuple(rng.uniform(-0.3, 0.3, 3)),
                    'setpoint': tuple(rng.uniform(-0.4, 0.4, 3)),
                    'gains': (0.05 + 0.02 * k, 0.05, 0.5)})
    return out


def assert_same_records(log, k, want) -> float:
    """Vehicle k's records within 1e-9 (rad, V; rotor speeds relative) of the scalar run's."""
    assert log['angles'].shape[0] == want['angles'].shape[0], k
    gap = 0.0
    for name in ('angles', 'measured_angles'):
        gap = max(gap, float(np.abs(log[name][:, :, k] - want[name]).max()))
    assert np.abs(log['voltages'][:, :, k] - want['voltages']).max() < 1e-9, k
    assert np.abs(log['rotor_speeds'][:, :, k] - want['rotor_speeds']).max() < 1e-9 * 1e3, k
    return gap


def compare(cases, configs, indices, duration):
    log, plant = batched_loop(cases, configs, indices, duration)
    gaps = []
    for k, c in enumerate(cases):
        want, state = scalar_loop(c['vehicle'], configs[k], indices[k], c['attitude'],
                                  c['setpoint'], c['gains'], duration)
        gaps.append(assert_same_records(log, k, want))
        assert np.abs(plant.state[:, k] - state).max() < 1e-9, k
    assert max(gaps) < 1e-9, gaps
    return log, plant, gaps


def test_lyapunov_loop_with_per_vehicle_faults_battery_noise_and_wind():
    weak = {'enabled': True, 'cells': 2, 'capacity': 0.2, 'initial_soc': 0.15,
            'internal_resistance': 0.3}
    configs = [
        None,
        config(faults=[{'kind': 'efficiency', 'motor': 2, 'start': 0.5, 'scale': 0.8},
                       {'kind': 'stuck', 'motor': 1, 'start': 0.8, 'end': 1.0}]),
        config(battery=weak),
        config(seed=3, imu=NOISE),
        config(seed=4, wind=WIND, drag=DRAG),
        config(seed=5, imu=NOISE, battery={'enabled': True}, wind=WIND, drag=DRAG,
               faults=[{'kind': 'propeller', 'motor': 3, 'start': 0.3, 'thrust_scale': 0.9}]),
    ]
    log, plant, _ = compare(cases(6), configs, [0, 1, 2, 3, 4, 11], 1.0)
    assert plant.realism.limited_steps[2] > 0  # the weak pack capped the motors


def test_lyapunov_loop_on_delayed_and_estimated_states():
    """A 4 ms delay on every vehicle, the Mahony estimate on some: the law answers later."""
    delay = dict(NOISE, delay=0.004)
    configs = [config(seed=1, imu=delay),
               config(seed=1, imu=delay, orientation={'estimator': 'mahony'}),
               config(seed=2, imu={'delay': 0.004}, orientation={'estimator': 'mahony',
                                                                 'kp': 4.0}),
               config(seed=2, imu={'delay': 0.004}, battery={'enabled': True})]
    log, _, _ = compare(cases(4), configs, [0, 1, 2, 3], 1.0)
    # held at hover for the delay: the first answer is to the sample of t = 0, at 4 ms
    assert log.times[0] == 0.0 and log['angles'].shape[0] == 498
    # the law saw the Mahony estimate; the attitude record is the truth of the same instants
    assert np.abs(log['measured_angles'][:, :, 1] - log['angles'][:, :, 1]).max() > 1e-5


def test_batch_from_the_realism_scenario_file():
    """closed_loop_from_scenarios takes the file's realism section; vehicle k is stream k."""
    scenario = load_scenario(str(SCENARIOS / 'realism_roll_step_pid.yaml'))
    # the file's motor fault (at 3 s) moved to 0.5 s, to keep the test short
    fault = replace(scenario.realism.faults[0], start=0.5)
    scenario = replace(scenario, realism=replace(scenario.realism, faults=(fault,)))
    duration = 1.0
    loop = closed_loop_from_scenarios([scenario, scenario], vehicle_indices=[0, 3])
    log = loop.run(duration, record=RECORDED)
    vehicle = load_vehicle(scenario.vehicle_file)
    for k, index in enumerate((0, 3)):
        want, state = scalar_loop(
            vehicle, scenario.realism, index, scenario.initial_attitude, None, scenario.gains,
            duration, law='pid', law_parameters=scenario.law_parameters,
            references=scenario.references())
        assert assert_same_records(log, k, want) < 1e-9
        assert np.abs(loop.plant.state[:, k] - state).max() < 1e-9
    # two streams, two noises: the vehicles' measurements differ
    assert np.abs(log['measured_angles'][:, :, 0] - log['measured_angles'][:, :, 1]).max() > 1e-6


_BIT_IDENTICAL = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import test_batched_realism as t
delay = dict(t.NOISE, delay=0.004)
configs = [t.config(seed=1, imu=delay, orientation={'estimator': 'mahony'}),
           t.config(seed=5, imu=delay, battery={'enabled': True}, wind=t.WIND, drag=t.DRAG,
                    faults=[{'kind': 'propeller', 'motor': 3, 'start': 0.3,
                             'thrust_scale': 0.9}])]
c = t.cases(2)
log, plant = t.batched_loop(c, configs, [0, 1], 0.6)
same = []
for k in range(2):
    want, s = t.scalar_loop(c[k]['vehicle'], configs[k], k, c[k]['attitude'],
                            c[k]['setpoint'], c[k]['gains'], 0.6)
    same.append(bool(all((log[name][:, :, k] == want[name]).all() for name in t.RECORDED)
                     and (plant.state[:, k] == s).all()))
print(json.dumps(same))
"""


def test_bit_identical_when_numpy_uses_libm_transcendentals():
    """With numpy's AVX-512 loops off the loop with realism (Mahony too) is the scalar run."""
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES='X86_V4 AVX512_SKX AVX512_CLX AVX512_CNL '
               'AVX512_ICL AVX512_SPR')
    done = subprocess.run([sys.executable, '-c', _BIT_IDENTICAL, str(Path(__file__).parent)],
                          env=env, capture_output=True, text=True, timeout=300, check=True)
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [True, True]


def test_loop_refuses_an_imu_rate_other_than_the_control_rate():
    """The law answers every IMU sample (run_closed_loop's rule): the periods must agree."""
    c = cases(1)
    plant = BatchedSimulation([OS4], 'attitude', 1e-3, realism=[config(imu=NOISE)],
                              imu_rate=250.0)
    reference = BatchedReference(np.zeros((3, 1)), [None])
    law = BatchedLyapunovLaw([OS4], [c[0]['gains']])
    with pytest.raises(ValueError, match=r'realism IMU period 4 physics steps: must be the '
                       r'control period \(2\)'):
        BatchedClosedLoop(plant, [OS4], law, reference, 0.002)
