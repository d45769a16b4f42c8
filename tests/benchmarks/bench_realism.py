"""
Cost of the realism models (issue #14) per physics step of the scalar plant.

``Simulation.advance_steps`` of the OS4 on the test stand, 1 ms physics step, 500 Hz IMU, 6 V on
the four motors, 5000 physics steps per repetition, for: realism off (the paper's plant), each
model alone (IMU noise with a 2 ms delay, battery, one efficiency fault, Dryden wind with
RotorPy's drag coefficients) and all of them. Repetitions are interleaved (every case once,
then again) and the median printed, so a load change on a shared machine hits every case.
Prints numbers only (no pass/fail).

Usage: python tests/benchmarks/bench_realism.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any, Optional

from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.realism import realism_from_mapping
from quad_plant.simulation import Simulation

STEPS = 5000
CASES: dict[str, Optional[dict[str, Any]]] = {
    'off': None,
    'imu noise + delay': {'imu': {'gyroscope_noise_density': 1.7e-4,
                                  'accelerometer_noise_density': 2e-3, 'delay': 0.002}},
    'battery': {'battery': {'enabled': True}},
    'fault': {'faults': [{'kind': 'efficiency', 'motor': 2, 'start': 0.0, 'scale': 0.8}]},
    'wind + drag': {'wind': {'enabled': True, 'speed_20ft': 5.0},
                    'drag': {'body': [5e-3, 5e-3, 1e-2], 'rotor': [1.19e-4, 2.32e-4]}},
}
CASES['all'] = {key: value for case in list(CASES.values())[1:] if case
                for key, value in case.items()}


def per_step(vehicle: Any, case: Optional[dict[str, Any]]) -> float:
    """Return the wall time of one physics step [s] with ``case`` (taking the imu states)."""
    sim = Simulation(vehicle, realism=None if case is None else realism_from_mapping(case),
                     imu_rate=500.0)
    started = time.perf_counter()
    for _ in range(STEPS // 2):
        sim.advance_steps((6.0,) * 4, 2)
        if sim.sensor_delay_line:
            sim.take_due_states()
    return (time.perf_counter() - started) / STEPS


def main() -> None:
    """Measure and print every case."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    vehicle = load_vehicle(default_vehicle_file())
    times: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(args.repeat):
        for name, case in CASES.items():
            times[name].append(per_step(vehicle, case))
    for name, values in times.items():
        print(f'{name:18s} {statistics.median(values) * 1e6:7.1f} us per physics step')


if __name__ == '__main__':
    main()
