"""
Many vehicles in one lockstep: vehicle-steps per second for N = 1, 2, 4 (and 8 unless --quick).

Each case starts N lockstep vehicles (``plant_node`` + ``controller_node``, 500 Hz control,
physics 1 ms) and one ``lockstep_coordinator``, with the remappings of the README; nothing else
subscribes. Rate = N x the mean over the plants of (control steps between the plant's first
and last progress lines, "sim time S s of T s", logged every T/10) / (wall time between their
log stamps): start-up is left out. The reference row is one vehicle without a coordinator (its
plant publishes /clock itself, its controller answers it directly): what the extra hop through
the coordinator costs.

No target: the number is information (the 2 cores are shared by every process of the case).

Usage: python tests/benchmarks/bench_multi_vehicle_lockstep.py [--quick] [--json PATH]
"""

from __future__ import annotations

import os
import re
import sys
import time
from typing import Any, Optional

import benchlib

DOMAIN = int(os.environ.get('QUAD_BENCH_DOMAIN_BASE', '80')) + 8
CONTROL_PERIOD = 0.002
START_TIMEOUT = 120.0
PROGRESS = re.compile(r'^sim time ([0-9.]+) s of ')


def vehicle_processes(env: dict[str, str], names: list[str], sim_time: float,
                      coordinated: bool) -> list[benchlib.Process]:
    """Start every vehicle's controller and plant (remapped for the coordinator or not)."""
    processes = []
    for name in names:
        remap = ['-r', 'motor_command:=pending_motor_command'] if coordinated else []
        processes.append(benchlib.Process(f'{name} controller', [
            benchlib.install_exe('quad_control', 'controller_node'), '--ros-args',
            '-r', f'__ns:=/{name}', *remap, '-p', 'use_sim_time:=true'], env))
    for name in names:
        remap = ['-r', '/clock:=plant_clock', '-p', 'min_subscribers:=2'] if coordinated \
            else []
        processes.append(benchlib.Process(f'{name} plant', [
            benchlib.install_exe('quad_plant', 'plant_node'), '--ros-args', '-r',
            f'__ns:=/{name}', *remap, '-p', 'time_mode:=lockstep',
            '-p', f'max_sim_time:={sim_time}', '-p', 'exit_when_done:=true',
            '-p', 'lockstep_timeout:=10.0'], env))
    return processes


def progress_rate(process: benchlib.Process) -> tuple[float, float, float]:
    """
    Return (steps, wall seconds, steps/s) between a plant's first and last progress lines.

    The plant logs ``sim time S s of T s`` every T/10 of simulated time; its log stamps are
    wall time. Start-up (before the first line, at T/10) is left out.
    """
    marks = [(wall, float(PROGRESS.match(message)[1]))
             for wall, _, message in benchlib.log_records(process.stderr)
             if PROGRESS.match(message)]
    if len(marks) < 3:
        raise RuntimeError(f'{process.name}: {len(marks)} progress lines')
    (wall0, sim0), (wall1, sim1) = marks[0], marks[-1]
    steps = (sim1 - sim0) / CONTROL_PERIOD
    return steps, wall1 - wall0, steps / (wall1 - wall0)


def run_case(count: int, sim_time: float, coordinated: bool = True) -> dict[str, Any]:
    """Run one case; return its rate [vehicle-steps/s] and what it was measured on."""
    env = benchlib.ros_env(DOMAIN)
    names = [f'v{i}' for i in range(count)]
    processes: list[benchlib.Process] = []
    try:
        if coordinated:
            processes.append(benchlib.Process('coordinator', [
                benchlib.install_exe('quad_plant', 'lockstep_coordinator'), '--ros-args',
                '-p', f'vehicles:=[{", ".join(names)}]'], env))
        processes += vehicle_processes(env, names, sim_time, coordinated)
        plants = [p for p in processes if p.name.endswith('plant')]
        deadline = time.monotonic() + START_TIMEOUT + 10 * sim_time * count
        for plant in plants:
            if plant.wait(max(deadline - time.monotonic(), 1.0)) is None:
                raise RuntimeError(f'N={count}: {plant.name} did not finish')
        rates = [progress_rate(plant) for plant in plants]
        cpu = {p.name: p.cpu_samples[-1][1] for p in processes if p.cpu_samples}
    finally:
        for process in reversed(processes):
            process.stop()
    return {'vehicles': count, 'coordinated': coordinated,
            'rate': count * sum(r[2] for r in rates) / len(rates),
            'per_vehicle': [r[2] for r in rates], 'wall_s': max(r[1] for r in rates),
            'cpu_s': cpu, 'load': os.getloadavg()[0]}


def collect(quick: bool = False) -> dict[str, Any]:
    """Run N = 1, 2, 4 (8) with the coordinator and one vehicle without; return rows."""
    sim_time = 2.0 if quick else 6.0
    counts = (1, 2, 4) if quick else (1, 2, 4, 8)
    rows, details = [], {'sim_time_s': sim_time, 'cases': []}
    alone: Optional[float] = None
    try:
        case = run_case(1, sim_time, coordinated=False)
        details['cases'].append(case)
        alone = case['rate']
        rows.append(benchlib.row('lockstep_alone', 'one lockstep vehicle, no coordinator',
                                 'steps/s', alone, lower_is_better=False))
    except RuntimeError as error:
        rows.append(benchlib.error_row('lockstep_alone', 'one lockstep vehicle', str(error)))
    for count in counts:
        key = f'lockstep_{count}_vehicles'
        metric = f'{count} vehicles in one lockstep (coordinator)'
        try:
            case = run_case(count, sim_time)
        except RuntimeError as error:
            rows.append(benchlib.error_row(key, metric, str(error)))
            continue
        details['cases'].append(case)
        rows.append(benchlib.row(key, metric, 'vehicle-steps/s', case['rate'], alone,
                                 'one vehicle alone', lower_is_better=False,
                                 note=f'{case["rate"] / count:.0f} steps/s per vehicle, '
                                      f'coordinator CPU {case["cpu_s"].get("coordinator", 0):.1f}'
                                      f' s, load {case["load"]:.1f}'))
    return {'rows': rows, 'details': details}


if __name__ == '__main__':
    benchlib.use_source_tree()
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[1]))
