"""
The batched core (issue #15) against the scalar core it must reproduce, vehicle by vehicle.

Plant and mixer are bit-identical (no transcendental function: only +, -, *, /, sqrt in the
same order). The laws call sin, cos, tan, atan2, asin, exp, log: numpy's AVX-512 (SVML)
versions round some results differently from libm's by one unit in the last place, so the
closed loops are compared to 1e-9 rad (the measured gap is ~1e-15, docs/BATCHED.md), and once
more in a subprocess with numpy's AVX-512 dispatch disabled, where they are bit-identical.
"""

from __future__ import annotations

from dataclasses import replace
import json
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from quad_control.attitude_controller import AttitudeController
from quad_control.batched.fuzzy_lyapunov import (BatchedFuzzyLyapunovLaw,
                                                 scaled_controller_systems)
from quad_control.batched.lqr import BatchedLqrLaw
from quad_control.batched.lyapunov import BatchedLyapunovLaw
from quad_control.batched.mixer import BatchedMixer
from quad_control.batched.pid import BatchedPidLaw
from quad_control.batched.reference import BatchedReference
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
from quad_control.fuzzy.batched_system import BatchedFuzzySystem, scaled_fuzzy_system
from quad_control.laws.fuzzy_lyapunov import FuzzyLyapunovLaw
from quad_control.mixer import Mixer
from quad_control.reference import (PAPER_TRACKING, ReferenceGenerator, sinusoid_trajectory)
from quad_control.simulation.batched_closed_loop import (BatchedClosedLoop,
                                                         closed_loop_from_scenarios)
from quad_control.simulation.closed_loop import run_closed_loop
from quad_control.simulation.scenario import load_scenario
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.batched_dynamics import BatchedSimulation
from quad_plant.disturbance import DisturbanceSchedule, TorquePulse
from quad_plant.simulation import Simulation

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'scenarios'
OS4 = load_vehicle(default_vehicle_file())
SYSTEMS = load_fuzzy_controller_file(default_fuzzy_file())
#: numpy dispatch targets whose float64 transcendental functions are not libm's (SVML).
SVML_OFF = 'X86_V4 AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR'


def random_vehicle(rng: np.random.Generator, tabulated: bool = False):
    """OS4 with inertia, arm, rotor inertia and motor constants drawn within +-30 / 10 %."""
    motor = replace(OS4.motor, torque_constant=OS4.motor.torque_constant * rng.uniform(0.9, 1.1),
                    resistance=OS4.motor.resistance * rng.uniform(0.9, 1.1),
                    inertia=OS4.motor.inertia * rng.uniform(0.8, 1.2))
    vehicle = replace(OS4, inertia_xx=OS4.inertia_xx * rng.uniform(0.7, 1.3),
                      inertia_yy=OS4.inertia_yy * rng.uniform(0.7, 1.3),
                      inertia_zz=OS4.inertia_zz * rng.uniform(0.8, 1.2),
                      arm_length=OS4.arm_length * rng.uniform(0.9, 1.1),
                      rotor_inertia=OS4.rotor_inertia * rng.uniform(0.5, 1.5), motor=motor)
    if tabulated:
        vehicle = replace(vehicle, thrust_model='tabulated',
                          tabulated_thrust_coefficient=3.13e-5 * rng.uniform(0.9, 1.1),
                          tabulated_drag_coefficient=7.5e-7 * rng.uniform(0.8, 1.2))
    return vehicle


# -- plant -----------------------------------------------------------------------------------
@pytest.mark.parametrize('mode', ['attitude', 'free_flight'])
def test_plant_is_bit_identical_to_the_scalar_plant(mode):
    rng = np.random.default_rng(15)
    n = 5
    vehicles = [random_vehicle(rng, tabulated=(mode == 'free_flight' or k % 2 == 1))
                for k in range(n)]
    attitudes = rng.uniform(-3.0, 3.0, (n, 3))
    attitudes[:, 1] = rng.uniform(-1.5, 1.5, n)
    attitudes[0] = (0.0, math.radians(90.0), 0.0)  # through the Euler singularity
    rates = rng.uniform(-2.0, 2.0, (n, 3))
    pulses = [[TorquePulse(0.05, 0.1, tuple(rng.uniform(-0.05, 0.05, 3))),
               TorquePulse(0.1, 0.07, tuple(rng.uniform(-0.05, 0.05, 3)))]
              if k % 2 == 0 else [] for k in range(n)]
    batch = BatchedSimulation(vehicles, mode, 1e-3, attitudes, rates, disturbances=pulses)
    scalars = []
    for k in range(n):
        sim = Simulation(vehicles[k], mode, 1e-3, attitudes[k], rates[k])
        sim.disturbances = DisturbanceSchedule(pulses[k])
        scalars.append(sim)
    for _ in range(30):
        volts = rng.uniform(-1.0, 12.0, (4, n))  # beyond both limits at times
        batch.advance_steps(volts, 7)
        for k, sim in enumerate(scalars):
            sim.advance_steps(list(volts[:, k]), 7)
    for k, sim in enumerate(scalars):
        assert batch.state[:, k].tolist() == sim.state, f'vehicle {k}'
        snap = sim.snapshot()
        roll, pitch, yaw = batch.euler_angles()
        assert abs(roll[k] - snap.roll) + abs(pitch[k] - snap.pitch) < 1e-12
        np.testing.assert_allclose(batch.specific_force()[:, k], snap.specific_force,
                                   rtol=0, atol=1e-12)
    assert batch.steps == 210 and batch.time_ns == scalars[0].time_ns


def test_free_flight_with_bemt_inflow_agrees_with_the_scalar_plant():
    """The rotors' b and d follow the inflow every step (hypot, x ** 3 may round unlike Python)."""
    rng = np.random.default_rng(16)
    n = 5
    vehicles = [OS4] + [random_vehicle(rng) for _ in range(n - 1)]
    attitudes = rng.uniform(-0.6, 0.6, (n, 3))
    batch = BatchedSimulation(vehicles, 'free_flight', 1e-3, attitudes)
    batch.state[14:17] = rng.uniform(-3.0, 3.0, (3, n))  # moving air over the rotors
    scalars = []
    for k in range(n):
        sim = Simulation(vehicles[k], 'free_flight', 1e-3, attitudes[k])
        sim.state[14:17] = batch.state[14:17, k].tolist()
        scalars.append(sim)
    for _ in range(20):
        volts = rng.uniform(3.0, 11.0, (4, n))
        batch.advance_steps(volts, 10)
        for k, sim in enumerate(scalars):
            sim.advance_steps(list(volts[:, k]), 10)
    for k, sim in enumerate(scalars):
        np.testing.assert_allclose(batch.state[:, k], sim.state, rtol=1e-12, atol=1e-12)
        b = sim.snapshot().thrust_coefficient
        assert abs(batch.params.b[k] - b) <= 1e-15 * b
    assert len({float(b) for b in batch.params.b}) == n  # the inflow moved b


def test_plant_refuses_bad_input_with_one_line():
    batch = BatchedSimulation([OS4, OS4])
    with pytest.raises(ValueError, match=r'must be \(4, 2\)'):
        batch.advance_steps(np.zeros((4, 3)), 1)
    with pytest.raises(ValueError, match='initial_attitudes: must be 2 rows'):
        BatchedSimulation([OS4, OS4], initial_attitudes=[(0.0, 0.0, 0.0)])


# -- mixer -----------------------------------------------------------------------------------
def test_mixer_is_bit_identical_to_the_scalar_mixer_inside_and_beyond_the_limits():
    rng = np.random.default_rng(7)
    vehicles = [OS4] + [random_vehicle(rng, tabulated=k % 2 == 0) for k in range(5)]
    n = 3000
    which = rng.integers(0, len(vehicles), n)
    fleet = [vehicles[k] for k in which]
    weight = OS4.mass * OS4.gravity
    thrust = weight * rng.choice([1.0, 0.2, 2.76, 4.0], n) * rng.uniform(0.9, 1.1, n)
    u1 = rng.normal(0.0, 1.0, n) * rng.choice([0.01, 1.0, 5.0], n)
    u2 = rng.normal(0.0, 1.0, n) * rng.choice([0.01, 1.0, 5.0], n)
    u3 = rng.normal(0.0, 1.0, n) * rng.choice([0.001, 0.05, 0.5], n)
    batch = BatchedMixer(fleet)
    out = batch.mix(thrust, u1, u2, u3)
    signs = batch.axis_saturation(thrust, u1, u2, u3, out)
    mixers = [Mixer(v) for v in vehicles]
    for k in range(n):
        want = mixers[which[k]].mix(float(thrust[k]), float(u1[k]), float(u2[k]),
                                    float(u3[k]))
        assert tuple(out.rotor_speeds[:, k]) == want.rotor_speeds, k
        assert tuple(out.voltages[:, k]) == want.voltages, k
        assert bool(out.saturated[k]) == want.saturated
        assert tuple(signs[:, k]) == want.axis_saturation
    assert 0.2 < out.saturated.mean() < 0.95  # both paths well exercised


# -- fuzzy systems ---------------------------------------------------------------------------
@pytest.mark.parametrize('axis, erfc', [('roll', 'scipy'), ('yaw', 'scipy'), ('yaw', 'libm')])
def test_fuzzy_system_gives_the_scalar_exact_centroid_with_per_vehicle_scales(axis, erfc):
    rng = np.random.default_rng(3)
    template = SYSTEMS[axis]
    n = 400
    # 12 scale combinations (one scalar system each), the first unscaled
    combos = np.vstack([np.ones(3), rng.uniform(0.5, 2.0, (11, 3))])
    which = rng.integers(0, len(combos), n)
    scales_in, scales_out = combos[which, :2].T, combos[which, 2]
    e = rng.normal(0.0, 0.3, n) * rng.choice([0.01, 1.0, 5.0], n)
    e_dot = rng.normal(0.0, 0.3, n) * rng.choice([0.0, 0.01, 1.0, 5.0], n)
    batch = BatchedFuzzySystem(template, n, scales_in, scales_out, erfc)
    got, fired = batch.evaluate_detailed(e, e_dot)
    span = template.output_range[1] - template.output_range[0]
    systems = [scaled_fuzzy_system(template, c[:2], c[2]) for c in combos]
    worst = 0.0
    for k in range(n):
        want, want_fired = systems[which[k]].evaluate_detailed(float(e[k]), float(e_dot[k]))
        assert bool(fired[k]) == want_fired
        gap = abs(got[k] - want)
        if which[k] == 0 and erfc == 'libm':
            assert gap <= 1e-16 * span, (k, got[k], want)  # unscaled: the scalar's operations
        worst = max(worst, gap / (span * scales_out[k]))
    assert worst < 1e-12, worst
    assert (~fired).sum() > 5 and fired.sum() > 200  # e_dot = 0: no rule fires


@pytest.mark.parametrize('axis', ['roll', 'yaw'])
def test_fuzzy_system_gives_the_scalar_output_on_the_from_rest_rule_base(axis):
    """The project's other shipped rule base (five output sets, eight rules)."""
    path = REPO / 'quad_control' / 'config' / 'fuzzy_lyapunov_from_rest.yaml'
    template = load_fuzzy_controller_file(str(path))[axis]
    rng = np.random.default_rng(5)
    n = 500
    e = rng.normal(0.0, 0.4, n) * rng.choice([0.01, 1.0, 4.0], n)
    e_dot = rng.normal(0.0, 0.4, n) * rng.choice([0.0, 0.01, 1.0, 4.0], n)
    got = BatchedFuzzySystem(template, n).evaluate(e, e_dot)
    want = [template.evaluate(float(x), float(y)) for x, y in zip(e, e_dot)]
    span = template.output_range[1] - template.output_range[0]
    assert np.abs(got - want).max() < 1e-12 * span


def test_fuzzy_scales_are_validated():
    with pytest.raises(ValueError, match='fuzzy scales: must be finite numbers > 0'):
        BatchedFuzzySystem(SYSTEMS['roll'], 2, np.ones((2, 2)), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="'e_ddot': allowed: e, e_dot, u"):
        BatchedFuzzyLyapunovLaw([OS4], SYSTEMS, [{'roll': {'e_ddot': 2.0}}])


# -- closed loops ----------------------------------------------------------------------------
def scalar_run(plant_vehicle, controller_vehicle, law, attitude, rates, setpoint, trajectory,
               pulses, duration, gains=(0.05, 0.05, 0.5), scales=None):
    """Run the scalar loop of one vehicle: angles (K, 3) and voltages (K, 4)."""
    sim = Simulation(plant_vehicle, 'attitude', 1e-3, attitude, rates)
    sim.disturbances = DisturbanceSchedule(pulses)
    controller = AttitudeController(controller_vehicle, law, gains,
                                    law_parameters=scales if law in ('lqr', 'pid') else None)
    if law == 'fuzzy':
        controller.laws['fuzzy'] = FuzzyLyapunovLaw(
            controller_vehicle, systems=scaled_controller_systems(SYSTEMS, scales))
    references = ReferenceGenerator()
    references.set_setpoint(*setpoint)
    if trajectory is not None:
        references.set_trajectory(trajectory, 0.0)
    log = run_closed_loop(sim, controller, references, duration, 0.002)
    return (np.array([[s.roll, s.pitch, s.yaw] for s in log.plant]),
            np.array([o.voltages for o in log.outputs]))


def random_cases(law: str, count: int, seed: int) -> list[dict]:
    """Random vehicles, mismatched controller files, gains, scales, attitudes, steps, pulses."""
    rng = np.random.default_rng(seed)
    trajectory = sinusoid_trajectory(PAPER_TRACKING['amplitudes'],
                                     PAPER_TRACKING['frequencies'], 63.0)
    cases = []
    for k in range(count):
        plant = random_vehicle(rng, tabulated=k % 3 == 1)
        cases.append({
            'plant': plant, 'controller': plant if k % 2 else random_vehicle(rng),
            'attitude': tuple(rng.uniform(-0.8, 0.8, 3)),
            'rates': tuple(rng.uniform(-1.0, 1.0, 3)),
            'setpoint': tuple(rng.uniform(-1.0, 1.0, 3)),
            'trajectory': trajectory if k % 4 == 3 else None,
            'pulses': [TorquePulse(float(rng.uniform(0.2, 1.0)), 0.3,
                                   tuple(rng.uniform(-0.05, 0.05, 3)))] if k % 2 else [],
            'gains': tuple(rng.uniform(0.02, 0.2, 2)) + (float(rng.uniform(0.1, 1.0)),),
            'scales': ({'roll': {'e': rng.uniform(0.5, 2), 'u': rng.uniform(0.5, 2)},
                        'yaw': {'e_dot': rng.uniform(0.5, 2)}} if k % 2 else None),
        })
    return cases


def paper_cases(law: str) -> list[dict]:
    """Return the paper's two scenarios of this law, as cases."""
    cases = []
    for name in (f'paper_roll_step_{law}', f'paper_tracking_{law}'):
        sc = load_scenario(str(SCENARIOS / f'{name}.yaml'))
        cases.append({'plant': load_vehicle(sc.vehicle_file),
                      'controller': load_vehicle(sc.controller_vehicle_file),
                      'attitude': sc.initial_attitude, 'rates': (0.0, 0.0, 0.0),
                      'setpoint': sc.setpoint or (0.0, 0.0, 0.0),
                      'trajectory': sc.build_trajectory(), 'pulses': [], 'gains': sc.gains,
                      'scales': None, 'name': name})
    return cases


def batched_run(law: str, cases: list[dict], duration: float, erfc: str = 'scipy'):
    """One batched loop over every case: angles (K, 3, N), voltages (K, 4, N)."""
    plants = [c['plant'] for c in cases]
    controllers = [c['controller'] for c in cases]
    sim = BatchedSimulation(plants, 'attitude', 1e-3, [c['attitude'] for c in cases],
                            [c['rates'] for c in cases],
                            disturbances=[c['pulses'] for c in cases])
    reference = BatchedReference(np.array([c['setpoint'] for c in cases]).T,
                                 [c['trajectory'] for c in cases])
    if law == 'lyapunov':
        batch_law = BatchedLyapunovLaw(controllers, [c['gains'] for c in cases])
    elif law == 'lqr':
        batch_law = BatchedLqrLaw(controllers, [c['scales'] for c in cases])
    elif law == 'pid':
        batch_law = BatchedPidLaw(controllers, [c['scales'] for c in cases])
    else:
        batch_law = BatchedFuzzyLyapunovLaw(controllers, SYSTEMS, [c['scales'] for c in cases],
                                            erfc)
    loop = BatchedClosedLoop(sim, controllers, batch_law, reference, 0.002)
    log = loop.run(duration, record=('angles', 'voltages'))
    return log['angles'], log['voltages']


def compare(law: str, cases: list[dict], duration: float) -> list[float]:
    angles, volts = batched_run(law, cases, duration)
    gaps = []
    for k, c in enumerate(cases):
        want_angles, want_volts = scalar_run(c['plant'], c['controller'], law, c['attitude'],
                                             c['rates'], c['setpoint'], c['trajectory'],
                                             c['pulses'], duration, c['gains'], c['scales'])
        assert angles.shape[0] == want_angles.shape[0]
        gaps.append(float(np.abs(angles[:, :, k] - want_angles).max()))
        assert np.abs(volts[:, :, k] - want_volts).max() < 1e-9
    return gaps


def test_lyapunov_closed_loop_agrees_with_the_scalar_loop_to_1e_9_rad():
    cases = paper_cases('lyapunov') + random_cases('lyapunov', 5, 11)
    gaps = compare('lyapunov', cases, 2.5)
    assert max(gaps) < 1e-9, gaps


def test_fuzzy_closed_loop_on_the_paper_scenarios_agrees_to_1e_9_rad():
    """Measured over the whole 63 s tracking scenario: 2.8e-14 rad (docs/BATCHED.md)."""
    gaps = compare('fuzzy', paper_cases('fuzzy'), 2.0)
    assert max(gaps) < 1e-9, gaps


def test_fuzzy_closed_loop_on_random_vehicles_agrees_in_its_metrics():
    """
    Random fuzzy vehicles: the metrics agree, the samples only until a switch moves.

    Where e_dot crosses 0 a last-bit difference can move a switching instant by one update,
    and the two runs then part by up to ~3e-3 rad (measured on 24 random vehicles over 10 s,
    docs/BATCHED.md). So the RMS error and the final error of every vehicle are compared.
    """
    cases = random_cases('fuzzy', 5, 12)
    duration = 2.5
    angles, _ = batched_run('fuzzy', cases, duration)
    close = 0
    for k, c in enumerate(cases):
        want, _ = scalar_run(c['plant'], c['controller'], 'fuzzy', c['attitude'], c['rates'],
                             c['setpoint'], c['trajectory'], c['pulses'], duration,
                             c['gains'], c['scales'])
        got = angles[:, :, k]
        close += bool(np.abs(got - want).max() < 1e-9)
        if c['trajectory'] is None:
            target = np.array(c['setpoint'])
            rms_got = np.sqrt(np.mean((got - target) ** 2, axis=0))
            rms_want = np.sqrt(np.mean((want - target) ** 2, axis=0))
            np.testing.assert_allclose(rms_got, rms_want, rtol=0, atol=1e-4)
            np.testing.assert_allclose(got[-1], want[-1], rtol=0, atol=1e-2)
        assert np.abs(got - want).max() < 1e-2, k
    assert close >= 2, close


def test_lqr_closed_loop_agrees_with_the_scalar_loop_to_1e_9_rad():
    """LQR with own weights per vehicle ('scales' carries its lqr.* parameters here)."""
    cases = random_cases('lyapunov', 4, 13)
    rng = np.random.default_rng(13)
    for k, case in enumerate(cases):
        case['scales'] = ({'lqr.roll_q_angle': float(rng.uniform(0.5, 2.0)),
                           'lqr.yaw_r_torque': float(rng.uniform(200.0, 800.0))}
                          if k % 2 else None)
    gaps = compare('lqr', cases, 2.0)
    assert max(gaps) < 1e-9, gaps


def test_pid_closed_loop_agrees_with_the_scalar_loop_to_1e_9_rad():
    """PID with own gains, integrators frozen by the mixer's cut ('scales' = pid.* here)."""
    cases = random_cases('lyapunov', 5, 14)
    rng = np.random.default_rng(14)
    for k, case in enumerate(cases):
        case['scales'] = ({'pid.roll_rate_p': float(rng.uniform(0.03, 0.12)),
                           'pid.roll_rate_i': float(rng.uniform(0.0, 0.3)),
                           'pid.yaw_angle_p': float(rng.uniform(1.0, 4.0))}
                          if k % 2 else None)
    cases[0]['setpoint'] = (1.2, -1.0, 2.5)  # large: the mixer saturates
    gaps = compare('pid', cases, 2.0)
    assert max(gaps) < 1e-9, gaps


def test_batch_built_from_the_paper_scenarios_files():
    """closed_loop_from_scenarios flies the files as the scalar runner does."""
    sc = load_scenario(str(SCENARIOS / 'paper_roll_step_lyapunov.yaml'))
    pulse = load_scenario(str(SCENARIOS / 'disturbance_pulse_lyapunov.yaml'))
    loop = closed_loop_from_scenarios([sc, pulse])
    log = loop.run(1.0, record=('angles',))
    for k, s in enumerate((sc, pulse)):
        sim = Simulation(load_vehicle(s.vehicle_file), s.mode, s.physics_step,
                         s.initial_attitude)
        if s.disturbance is not None:
            sim.disturbances = DisturbanceSchedule([s.disturbance])
        controller = AttitudeController(load_vehicle(s.controller_vehicle_file), s.controller,
                                        s.gains)
        want = run_closed_loop(sim, controller, s.references(), 1.0, s.control_period)
        got = log['angles'][:, :, k]
        assert np.abs(got - [[p.roll, p.pitch, p.yaw] for p in want.plant]).max() < 1e-12
    with pytest.raises(ValueError, match='controller'):
        closed_loop_from_scenarios(
            [sc, load_scenario(str(SCENARIOS / 'paper_roll_step_fuzzy.yaml'))])


_BIT_IDENTICAL = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import test_batched_core as t
out = {}
for law, seed in (('lyapunov', 21), ('fuzzy', 22)):
    cases = t.paper_cases(law) + t.random_cases(law, 2, seed)
    angles, volts = t.batched_run(law, cases, 0.6, 'libm')
    same = []
    for k, c in enumerate(cases):
        a, v = t.scalar_run(c['plant'], c['controller'], law, c['attitude'], c['rates'],
                            c['setpoint'], c['trajectory'], c['pulses'], 0.6, c['gains'],
                            c['scales'])
        same.append([c['scales'] is None,
                     bool((angles[:, :, k] == a).all() and (volts[:, :, k] == v).all()),
                     float(abs(angles[:, :, k] - a).max())])
    out[law] = same
print(json.dumps(out))
"""


def test_bit_identical_when_numpy_uses_libm_transcendentals():
    """
    With numpy's AVX-512 (SVML) loops disabled every vehicle is bit for bit the scalar run.

    Except a vehicle with fuzzy scales: its centroid is the template's times the output
    scale, the scalar one integrates the scaled sets (same value to rounding).
    """
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=SVML_OFF)
    done = subprocess.run([sys.executable, '-c', _BIT_IDENTICAL, str(Path(__file__).parent)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    for law, rows in result.items():
        assert len(rows) == 4
        for unscaled, identical, gap in rows:
            assert identical or (not unscaled and gap < 1e-12), (law, rows)
    assert sum(identical for _, identical, _ in result['fuzzy']) >= 3, result
