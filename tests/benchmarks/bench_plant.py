"""
Plant speed: our RK4 step of the full model against RotorPy 3.0's Multirotor, same run.

Ours: ``Simulation.advance_steps`` of the OS4 (share/quad_msgs_util/config/os4.yaml), 1 ms physics
step, hover voltage held on the four motors, in attitude mode (test stand, 11 states with the
default quaternion attitude) and in free flight (17 states, BEMT inflow refreshed every step);
also the Euler-angle attitude model of the first releases (attitude mode, 10 states), for the
cost of the quaternion (information).

Reference: ``rotorpy.vehicles.multirotor.Multirotor.step`` over 1 ms with constant motor-speed
commands (``cmd_motor_speeds``, its default integrator: scipy ``solve_ivp`` RK45, aero on).
The row uses a parameter dict adapted to the OS4 (mass, inertia, '+' rotor layout at the arm
length, thrust b and drag d of our BEMT hover, motor time constant of our motor model at hover,
top speed at voltage_max, no drag coefficients): the same vehicle at the same hover, so both
integrators see the same dynamics. RotorPy's own ``crazyflie_params`` is measured too (JSON
details). Hover with constant commands is RotorPy's easiest case (RK45 takes a single internal
step); a manoeuvre would only make it slower, our fixed step costs the same.

Repetitions are interleaved (ours, RotorPy, ours, RotorPy, ...) and medians reported, so a
load change on a shared machine hits both. Simulated seconds per wall second at 1 kHz physics
= 1 ms / time per step.

Usage: python tests/benchmarks/bench_plant.py [--quick] [--json PATH]
"""

from __future__ import annotations

import sys
import time
from typing import Any

import benchlib

benchlib.use_source_tree()

TARGET_RATIO = 50.0
STEP = 1e-3


def os4_rotorpy_params(vehicle: Any) -> dict[str, Any]:
    """Return RotorPy ``quad_params`` for our vehicle (rotors 1 front, 2 right, 3 rear, 4 left)."""
    import numpy as np
    arm = vehicle.arm_length
    b, d = vehicle.thrust_coefficient, vehicle.drag_coefficient
    motor = vehicle.motor
    hover = vehicle.hover_rotor_speed
    return {
        'mass': vehicle.mass, 'Ixx': vehicle.inertia_xx, 'Iyy': vehicle.inertia_yy,
        'Izz': vehicle.inertia_zz, 'Ixy': 0.0, 'Iyz': 0.0, 'Ixz': 0.0, 'num_rotors': 4,
        'rotor_pos': {'r1': np.array([arm, 0.0, 0.0]), 'r2': np.array([0.0, -arm, 0.0]),
                      'r3': np.array([-arm, 0.0, 0.0]), 'r4': np.array([0.0, arm, 0.0])},
        # RotorPy's yaw moment is +k_m w^2 z per direction +1; ours: rotors 1, 3 react -z.
        'rotor_directions': np.array([-1, 1, -1, 1]), 'rI': np.array([0.0, 0.0, 0.0]),
        'c_Dx': 0.0, 'c_Dy': 0.0, 'c_Dz': 0.0, 'k_eta': b, 'k_m': d, 'k_d': 0.0, 'k_z': 0.0,
        'k_h': 0.0, 'k_flap': 0.0, 'tau_m': motor.time_constant(hover, d),
        'rotor_speed_min': 0.0, 'rotor_speed_max': motor.steady_speed(motor.voltage_max, d),
        'motor_noise_std': 0.0, 'k_w': 1.0, 'k_v': 10.0, 'kp_att': 3000.0, 'kd_att': 360.0,
    }


def _rotorpy_stepper(params: dict[str, Any], hover: float):
    """Return a function that steps one RotorPy Multirotor ``n`` times by 1 ms."""
    import numpy as np
    from rotorpy.vehicles.multirotor import Multirotor
    speeds = np.full(4, float(hover))
    initial = {'x': np.zeros(3), 'v': np.zeros(3), 'q': np.array([0.0, 0.0, 0.0, 1.0]),
               'w': np.zeros(3), 'wind': np.zeros(3), 'rotor_speeds': speeds.copy()}
    vehicle = Multirotor(params, initial_state=initial)
    control = {'cmd_motor_speeds': speeds.copy()}
    box = {'state': {k: v.copy() for k, v in initial.items()}}

    def run(n: int) -> float:
        state = box['state']
        t0 = time.perf_counter()
        for _ in range(n):
            state = vehicle.step(state, control, STEP)
        elapsed = time.perf_counter() - t0
        box['state'] = state
        return elapsed / n

    return run, box


def _ours_stepper(vehicle: Any, mode: str, attitude_model: str = 'quaternion'):
    from quad_plant.simulation import Simulation
    sim = Simulation(vehicle, mode, physics_step=STEP, attitude_model=attitude_model)
    volts = [sim.hover_voltage] * 4

    def run(n: int) -> float:
        t0 = time.perf_counter()
        sim.advance_steps(volts, n)
        return (time.perf_counter() - t0) / n

    return run, sim


def collect(quick: bool = False) -> dict[str, Any]:
    """Run the interleaved repetitions; return rows and details."""
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    vehicle = load_vehicle(default_vehicle_file())
    reps, n_ours, n_theirs = (5, 1000, 60) if quick else (15, 3000, 200)
    runners: dict[str, Any] = {}
    states: dict[str, Any] = {}
    for mode in ('attitude', 'free_flight'):
        runners[mode], states[mode] = _ours_stepper(vehicle, mode)
    runners['attitude_euler'], states['attitude_euler'] = _ours_stepper(vehicle, 'attitude',
                                                                        'euler')
    details: dict[str, Any] = {'vehicle': vehicle.name, 'physics_step_s': STEP,
                               'repetitions': reps, 'steps_per_repetition_ours': n_ours,
                               'steps_per_repetition_rotorpy': n_theirs}
    rotorpy_error = ''
    try:
        t0 = time.perf_counter()
        import rotorpy  # noqa: F401
        from rotorpy.vehicles.crazyflie_params import quad_params
        details['rotorpy_import_s'] = time.perf_counter() - t0
        try:
            from importlib.metadata import version
            details['rotorpy_version'] = version('rotorpy')
        except Exception:  # noqa: BLE001 - the version is information only
            details['rotorpy_version'] = 'unknown'
        params = os4_rotorpy_params(vehicle)
        runners['rotorpy_os4'], states['rotorpy_os4'] = _rotorpy_stepper(
            params, vehicle.hover_rotor_speed)
        cf_hover = (quad_params['mass'] * 9.81 / (4 * quad_params['k_eta'])) ** 0.5
        runners['rotorpy_crazyflie'], states['rotorpy_crazyflie'] = _rotorpy_stepper(
            quad_params, cf_hover)
        details['rotorpy_os4_params'] = {k: (v.tolist() if hasattr(v, 'tolist') else
                                             {kk: vv.tolist() for kk, vv in v.items()}
                                             if isinstance(v, dict) else v)
                                         for k, v in params.items()}
    except Exception as error:  # noqa: BLE001 - any failure of the peer is reported, not fatal
        rotorpy_error = f'RotorPy unavailable: {type(error).__name__}: {error}'
        details['rotorpy_error'] = rotorpy_error
        print(rotorpy_error, file=sys.stderr)
    order = ['attitude', 'rotorpy_os4', 'free_flight', 'rotorpy_crazyflie', 'attitude_euler']
    order = [k for k in order if k in runners]
    samples: dict[str, list[float]] = {k: [] for k in order}
    for k in order:  # warm-up: first calls, caches, lazy imports
        runners[k](10 if k.startswith('rotorpy') else 100)
    for _ in range(reps):
        for k in order:
            samples[k].append(runners[k](n_theirs if k.startswith('rotorpy') else n_ours))
    per_step = {k: benchlib.median(v) * 1e6 for k, v in samples.items()}
    details['us_per_step_median'] = per_step
    details['us_per_step_samples'] = {k: [x * 1e6 for x in v] for k, v in samples.items()}
    details['final_altitude_m'] = {
        'free_flight': states['free_flight'].snapshot().position[2],
        **({'rotorpy_os4': float(states['rotorpy_os4']['state']['x'][2])}
           if 'rotorpy_os4' in states else {})}

    ref_name = 'RotorPy' if not rotorpy_error else 'RotorPy import failed'
    ref = per_step.get('rotorpy_os4')
    rows = []

    def ratio_ok(_ours: float, ratio: float) -> bool:
        return ratio >= TARGET_RATIO

    for mode, label in (('attitude', 'attitude'), ('free_flight', 'free flight')):
        rows.append(benchlib.row(
            f'plant.us_per_step.{mode}', f'plant RK4 step, {label}', 'us', per_step[mode],
            ref, ref_name, lower_is_better=True, target='>= 50x', check=ratio_ok,
            note=rotorpy_error if mode == 'attitude' else ''))
    for mode, label in (('attitude', 'attitude'), ('free_flight', 'free flight')):
        rows.append(benchlib.row(
            f'plant.sim_s_per_wall_s.{mode}', f'plant sim s / wall s @1 kHz, {label}', 's/s',
            STEP / (per_step[mode] * 1e-6),
            STEP / (ref * 1e-6) if ref else None, ref_name, lower_is_better=False,
            target='>= 50x', check=ratio_ok))
    rows.append(benchlib.row(
        'plant.us_per_step.attitude_euler', 'plant RK4 step, attitude, Euler model', 'us',
        per_step['attitude_euler'], per_step['attitude'], 'quaternion model',
        lower_is_better=True, note='ratio > 1: the Euler model is faster'))
    if 'rotorpy_crazyflie' in per_step:
        details['rotorpy_crazyflie_vs_os4'] = per_step['rotorpy_crazyflie'] / ref
    return {'rows': rows, 'details': details}


if __name__ == '__main__':
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[0]))
