"""
Batched closed loop (issue #15): vehicle-steps per second, against the scalar core and RotorPy.

Workload: N = 4096 vehicles (OS4, inertia and motor constants varied per vehicle, initial
attitudes spread over +-0.3 rad), attitude mode, 1 ms physics steps (RK4 with the motor
model), the paper's tracking reference (scenarios/paper_tracking_*.yaml), control at the
scenarios' 500 Hz: each control update is the law, the tilt-compensated thrust and the mixer
with saturation, then two physics steps. One vehicle-step = one vehicle advanced by one
physics step with its share of control updates. Also measured: the law run at every physics
step (1 kHz, Lyapunov), the plant alone, and the Lyapunov loop with every realism model on
(REALISM below: IMU noise and a 2 ms delay, battery, a motor fault, Dryden wind and drag; each
vehicle its own streams), 1 process.

Both cores: the vehicle axis is split over worker processes (multiprocessing, fork), each
owning a BatchedClosedLoop of N / workers vehicles (vehicles are independent, so this is
the same computation); throughput = all vehicle-steps / (last worker's end - first
worker's start), workers released together by a barrier after building. Threads are
measured too (numpy releases the GIL inside each ufunc loop, but ~250 short calls per step
keep it held most of the time).

Scalar core: ``run_closed_loop`` (Simulation + AttitudeController) of the same scenario, one
vehicle per worker process, same pool sizes. RotorPy: ``Multirotor.step`` over 1 ms for a
sample of vehicles (the OS4 parameter dict of bench_plant.py, plant only, no controller),
time per vehicle-step extrapolated to N. RotorPy's published batched figure (its
``BatchedMultirotor``, PyTorch: "tens of thousands of steps per second" on CPU) is context,
not measured here.

Usage: python tests/benchmarks/bench_batched.py [--quick] [--json PATH]
       python tests/benchmarks/bench_batched.py --agreement   (docs/BATCHED.md's agreement
       table: the paper scenarios over their whole duration and 24 random vehicles per law
       over 10 s against the scalar core, with the helpers of
       tests/integration/test_batched_core.py;
       several minutes, not part of make bench)
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from typing import Any, Callable

import benchlib

benchlib.use_source_tree()

N = 4096
STEP = 1e-3
TARGETS = {'lyapunov': (3e6, 1e7), 'fuzzy': (5e5, 2e6)}
REPEATS = 3
#: The realism row's models (scenario ``realism:`` section), seed 1, vehicle index = position.
REALISM = {'seed': 1,
           'imu': {'gyroscope_noise_density': 1.6968e-4, 'gyroscope_random_walk': 1.9393e-5,
                   'accelerometer_noise_density': 2.0e-3, 'accelerometer_random_walk': 3.0e-3,
                   'delay': 0.002},
           'battery': {'enabled': True},
           'faults': [{'kind': 'efficiency', 'motor': 2, 'start': 0.1, 'scale': 0.8}],
           'wind': {'enabled': True, 'speed_20ft': 5.0},
           'drag': {'body': [5.0e-3, 5.0e-3, 1.0e-2], 'rotor': [1.19e-4, 2.32e-4],
                    'rotor_height': 0.02}}


def _fleet(law: str, count: int, offset: int, rate: float = 500.0, realism: bool = False):
    """Build a BatchedClosedLoop of ``count`` vehicles (vehicle indices from ``offset``)."""
    from dataclasses import replace

    import numpy as np

    from quad_control.simulation.batched_closed_loop import closed_loop_from_scenarios
    from quad_control.simulation.scenario import load_scenario
    from quad_msgs_util.vehicle_parameters import load_vehicle
    scenario = load_scenario(str(benchlib.REPO_ROOT / 'scenarios' /
                                 f'paper_tracking_{law}.yaml'))
    scenario = replace(scenario, control_rate=rate)
    base = load_vehicle(scenario.vehicle_file)
    rng = np.random.default_rng([15, offset])
    vehicles = [replace(base, inertia_xx=base.inertia_xx * f[0],
                        inertia_yy=base.inertia_yy * f[1], inertia_zz=base.inertia_zz * f[2],
                        motor=replace(base.motor, resistance=base.motor.resistance * f[3]))
                for f in rng.uniform(0.8, 1.2, (count, 4))]
    scenarios = [replace(scenario, initial_attitude=tuple(a))
                 for a in rng.uniform(-0.3, 0.3, (count, 3))]
    if realism:
        from quad_plant.realism import realism_from_mapping
        config = realism_from_mapping(REALISM)
        return closed_loop_from_scenarios(scenarios, vehicles, vehicles, realism=[config] * count,
                                          vehicle_indices=range(offset, offset + count))
    return closed_loop_from_scenarios(scenarios, vehicles, vehicles)


def _batched_job(law: str, count: int, offset: int, duration: float, what: str,
                 rate: float) -> Callable[[], tuple[float, float, int, float]]:
    """Build the work; return a callable that runs it and gives (start, end, vehicle-steps)."""
    loop = _fleet(law, count, offset, rate, realism=what == 'realism')
    loop.run(0.02)  # warm-up: first calls, caches

    def run() -> tuple[float, float, int, float]:
        c0 = time.thread_time()
        t0 = time.perf_counter()
        if what == 'plant':
            steps = loop.plant.steps_for(duration)
            loop.plant.advance_steps(loop.plant.voltages, steps)
        else:
            steps = round(duration / loop.control_period) * loop.steps_per_control
            loop.run(duration)
        return t0, time.perf_counter(), steps * count, time.thread_time() - c0

    return run


def _scalar_job(law: str, count: int, offset: int, duration: float, what: str,
                rate: float) -> Callable[[], tuple[float, float, int, float]]:
    """One scalar vehicle (Simulation + AttitudeController) per worker."""
    from quad_control.attitude_controller import AttitudeController
    from quad_control.simulation.closed_loop import run_closed_loop
    from quad_control.simulation.scenario import load_scenario
    from quad_plant.simulation import Simulation
    from quad_msgs_util.vehicle_parameters import load_vehicle
    scenario = load_scenario(str(benchlib.REPO_ROOT / 'scenarios' /
                                 f'paper_tracking_{law}.yaml'))
    vehicle = load_vehicle(scenario.vehicle_file)
    sim = Simulation(vehicle, 'attitude', STEP, (0.1, -0.1, 0.05))
    controller = AttitudeController(vehicle, law, scenario.gains)
    references = scenario.references()
    run_closed_loop(sim, controller, references, 0.02, 1.0 / rate)

    def run() -> tuple[float, float, int, float]:
        c0 = time.thread_time()
        t0 = time.perf_counter()
        run_closed_loop(sim, controller, references, duration, 1.0 / rate)
        return t0, time.perf_counter(), round(duration / STEP), time.thread_time() - c0

    return run


_JOBS = {'batched': _batched_job, 'scalar': _scalar_job}


def _worker(kind: str, args: tuple, barrier: Any, results: Any) -> None:
    run = _JOBS[kind](*args)
    barrier.wait()
    results.put(run())


def _measure_processes(kind: str, law: str, workers: int, count: int, duration: float,
                       what: str = 'loop', rate: float = 500.0) -> tuple[float, float]:
    """
    Vehicle-steps per wall second and per CPU second of ``workers`` processes.

    Best of REPEATS runs (each its own processes): on a shared machine the best run is
    the one least disturbed by other jobs; the CPU-second rate hardly depends on them.
    """
    best = (0.0, 0.0)
    for _ in range(REPEATS):
        wall, cpu = _measure_once(kind, law, workers, count, duration, what, rate)
        best = (max(best[0], wall), max(best[1], cpu))
    return best


def _measure_once(kind: str, law: str, workers: int, count: int, duration: float,
                  what: str, rate: float) -> tuple[float, float]:
    context = multiprocessing.get_context('fork')
    barrier = context.Barrier(workers)
    results = context.Queue()
    share = count // workers
    procs = [context.Process(target=_worker, args=(kind, (law, share, k * share, duration,
                                                          what, rate), barrier, results))
             for k in range(workers)]
    for p in procs:
        p.start()
    got = [results.get(timeout=600) for _ in procs]
    for p in procs:
        p.join()
    start = min(g[0] for g in got)
    end = max(g[1] for g in got)
    steps = sum(g[2] for g in got)
    return steps / (end - start), steps / sum(g[3] for g in got)


def _measure_threads(law: str, workers: int, count: int, duration: float) -> float:
    share = count // workers
    runs = [_batched_job(law, share, k * share, duration, 'loop', 500.0)
            for k in range(workers)]
    barrier = threading.Barrier(workers)
    got: list[tuple[float, float, int]] = []

    def body(run: Callable[[], tuple[float, float, int, float]]) -> None:
        barrier.wait()
        got.append(run())

    threads = [threading.Thread(target=body, args=(r,)) for r in runs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return sum(g[2] for g in got) / (max(g[1] for g in got) - min(g[0] for g in got))


def _rotorpy_per_step(samples: int, steps: int) -> tuple[float, str]:
    """Seconds per Multirotor.step (1 ms) over ``samples`` vehicles, or (nan, error)."""
    try:
        import numpy as np
        from bench_plant import _rotorpy_stepper, os4_rotorpy_params
        from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
        vehicle = load_vehicle(default_vehicle_file())
        params = os4_rotorpy_params(vehicle)
        times = []
        rng = np.random.default_rng(15)
        for _ in range(samples):
            run, box = _rotorpy_stepper(params, vehicle.hover_rotor_speed)
            box['state']['q'] = np.array([*rng.uniform(-0.1, 0.1, 3), 1.0])
            box['state']['q'] /= np.linalg.norm(box['state']['q'])
            run(5)
            times.append(run(steps))
        return benchlib.median(times), ''
    except Exception as error:  # noqa: BLE001 - the peer's failure is a row, not a stop
        return float('nan'), f'RotorPy unavailable: {type(error).__name__}: {error}'


def collect(quick: bool = False) -> dict[str, Any]:
    """Measure every configuration; rows and details."""
    global REPEATS
    REPEATS = 1 if quick else 3
    duration = 0.1 if quick else 0.5
    scalar_duration = 0.5 if quick else 2.0
    load_start = list(os.getloadavg())
    details: dict[str, Any] = {'vehicles': N, 'physics_step_s': STEP, 'control_rate_hz': 500,
                               'simulated_s_per_run': duration, 'load_average_start':
                               load_start, 'cpus': os.cpu_count()}
    rates: dict[str, float] = {}
    cpu: dict[str, float] = {}

    def measure(key: str, *args: Any, **kwargs: Any) -> None:
        rates[key], cpu[key] = _measure_processes(*args, **kwargs)

    for law in ('lyapunov', 'fuzzy'):
        for workers in (1, 2):
            measure(f'{law}.processes{workers}', 'batched', law, workers, N, duration)
            measure(f'scalar.{law}.processes{workers}', 'scalar', law, workers, workers,
                    scalar_duration)
        rates[f'{law}.threads2'] = _measure_threads(law, 2, N, duration)
    measure('lyapunov_1khz.processes2', 'batched', 'lyapunov', 2, N, duration, rate=1000.0)
    measure('plant.processes1', 'batched', 'lyapunov', 1, N, duration, 'plant')
    measure('plant.processes2', 'batched', 'lyapunov', 2, N, duration, 'plant')
    measure('lyapunov_realism.processes1', 'batched', 'lyapunov', 1, N, duration, 'realism')
    details['vehicle_steps_per_cpu_s'] = cpu
    per_step, rotorpy_error = _rotorpy_per_step(3 if quick else 8, 50 if quick else 200)
    rotorpy_rate = 1.0 / per_step if per_step == per_step else None
    details['rotorpy_s_per_vehicle_step'] = per_step
    details['rotorpy_s_per_4096_vehicle_step_extrapolated'] = per_step * N
    if rotorpy_error:
        details['rotorpy_error'] = rotorpy_error
    details['vehicle_steps_per_s'] = rates
    details['load_average_end'] = list(os.getloadavg())
    load = (f'load average {load_start[0]:.1f} at start, {details["load_average_end"][0]:.1f} '
            f'at end on {os.cpu_count()} CPUs: contended by other jobs')
    rows = []
    for law in ('lyapunov', 'fuzzy'):
        target, moonshot = TARGETS[law]
        # On a loaded machine a second process may not get a core: the faster pool counts.
        workers = 2 if rates[f'{law}.processes2'] >= rates[f'{law}.processes1'] else 1
        best = rates[f'{law}.processes{workers}']
        rows.append(benchlib.row(
            f'batched.{law}.vehicle_steps_per_s',
            f'batched {law} loop, N={N}, {workers} process{"es" if workers > 1 else ""}',
            'steps/s', best, rates[f'scalar.{law}.processes{workers}'],
            f'scalar core, {workers} process{"es" if workers > 1 else ""}',
            lower_is_better=False,
            target=f'>= {target:,.0f}/s', check=lambda ours, _r, t=target: ours >= t,
            note=(f'1 process {rates[f"{law}.processes1"]:,.0f}, 2 processes '
                  f'{rates[f"{law}.processes2"]:,.0f}, 2 threads '
                  f'{rates[f"{law}.threads2"]:,.0f}; per CPU second '
                  f'{cpu[f"{law}.processes2"]:,.0f} (x2 cores = '
                  f'{2 * cpu[f"{law}.processes2"]:,.0f}/s on an idle machine, a projection); '
                  f'moonshot {moonshot:,.0f}/s {"reached" if best >= moonshot else "not reached"}'
                  f'; best of {REPEATS} runs; {load}')))
        rows.append(benchlib.row(
            f'batched.{law}.vs_rotorpy', f'batched {law} loop vs RotorPy Multirotor.step',
            'steps/s', max(rates[f'{law}.processes2'], rates[f'{law}.processes1']), rotorpy_rate,
            'RotorPy step, 1 process (plant only)', lower_is_better=False,
            note=rotorpy_error or ('RotorPy: sample of vehicles, extrapolated; its published '
                                   'batched PyTorch figure (tens of thousands of steps/s on '
                                   'CPU) is context, not measured here')))
    rows.append(benchlib.row(
        'batched.lyapunov_1khz.vehicle_steps_per_s', 'batched lyapunov loop, law at 1 kHz',
        'steps/s', rates['lyapunov_1khz.processes2'], lower_is_better=False))
    rows.append(benchlib.row(
        'batched.lyapunov_realism.vehicle_steps_per_s',
        'batched lyapunov loop, every realism model on, 1 process', 'steps/s',
        rates['lyapunov_realism.processes1'], rates['lyapunov.processes1'],
        'realism off, 1 process', lower_is_better=False,
        note=(f'per CPU second {cpu["lyapunov_realism.processes1"]:,.0f} against '
              f'{cpu["lyapunov.processes1"]:,.0f} off: IMU noise + 2 ms delay, battery, a '
              'motor fault, Dryden wind and drag (REALISM)')))
    rows.append(benchlib.row(
        'batched.plant.vehicle_steps_per_s', 'batched plant alone (RK4 + motors), 2 processes',
        'steps/s', rates['plant.processes2'], rates['plant.processes1'], '1 process',
        lower_is_better=False))
    return {'rows': rows, 'details': details}


def agreement() -> dict[str, Any]:
    """Full-length agreement of the batched and the scalar core (prints as it goes)."""
    import numpy as np
    import test_batched_core as t
    out: dict[str, Any] = {}

    def gap(got: Any, want: Any) -> float:
        return float(np.abs(got - want).max())

    for law in ('lyapunov', 'fuzzy'):
        cases = t.paper_cases(law)
        angles, volts = t.batched_run(law, cases, 63.0)
        for k, case in enumerate(cases):
            duration = 30.0 if 'step' in case['name'] else 63.0
            a, v = t.scalar_run(case['plant'], case['controller'], law, case['attitude'],
                                case['rates'], case['setpoint'], case['trajectory'],
                                case['pulses'], duration, case['gains'], case['scales'])
            updates = a.shape[0]
            out[case['name']] = {'max_angle_gap_rad': gap(angles[:updates, :, k], a),
                                 'max_voltage_gap_V': gap(volts[:updates, :, k], v),
                                 'updates': updates}
            print(case['name'], out[case['name']], flush=True)
        cases = t.random_cases(law, 24, 40)
        angles, _ = t.batched_run(law, cases, 10.0)
        rows = []
        for k, case in enumerate(cases):
            a, _ = t.scalar_run(case['plant'], case['controller'], law, case['attitude'],
                                case['rates'], case['setpoint'], case['trajectory'],
                                case['pulses'], 10.0, case['gains'], case['scales'])
            d = np.abs(angles[:, :, k] - a).max(axis=1)
            rows.append({'scaled': case['scales'] is not None, 'max_gap_rad': float(d.max()),
                         'first_above_1e-9_s': (float(np.argmax(d > 1e-9)) * 0.002
                                                if d.max() > 1e-9 else None)})
        gaps = [r['max_gap_rad'] for r in rows]
        out[f'random_{law}_24x10s'] = {
            'max_gap_rad': max(gaps), 'median_gap_rad': float(np.median(gaps)),
            'within_1e-9': sum(g < 1e-9 for g in gaps), 'vehicles': rows}
        print(law, 'random:', {k: v for k, v in out[f'random_{law}_24x10s'].items()
                               if k != 'vehicles'}, flush=True)
    return out


if __name__ == '__main__':
    if sys.argv[1:] == ['--agreement']:
        import json
        print(json.dumps(agreement(), indent=1))
        sys.exit(0)
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[0]))
