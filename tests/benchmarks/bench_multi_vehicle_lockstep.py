"""
Many vehicles in one lockstep: vehicle-steps per second for N = 1, 2, 4 (and 8 unless --quick).

Each case starts N lockstep vehicles (``plant_node`` + ``controller_node``, 500 Hz control,
physics 1 ms) and one ``lockstep_coordinator``, with the remappings of the README, and a probe
node here that subscribes to ``/clock`` only (100 Hz of simulated time: it loads the 2 cores
little). Rate = N x (simulated time between two /clock messages) / control period / (wall time
between their arrivals), over the middle 80 % of the run (start-up and the end left out).
The reference row is one vehicle without a coordinator (its plant publishes /clock itself):
what the extra hop through the coordinator costs.

No target: the number is information (the 2 cores are shared by every process of the case).

Usage: python tests/benchmarks/bench_multi_vehicle_lockstep.py [--quick] [--json PATH]
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Optional

import benchlib

DOMAIN = int(os.environ.get('QUAD_BENCH_DOMAIN_BASE', '80')) + 8
CONTROL_PERIOD = 0.002
START_TIMEOUT = 120.0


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


def run_case(count: int, sim_time: float, coordinated: bool = True) -> dict[str, Any]:
    """Run one case; return its rate [vehicle-steps/s] and what it was measured on."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    env = benchlib.ros_env(DOMAIN)
    names = [f'v{i}' for i in range(count)]
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = Node('bench_probe', context=context)
    arrivals: list[tuple[float, int]] = []
    node.create_subscription(
        Clock, '/clock', lambda m: arrivals.append((time.monotonic(), m.clock.sec * 10**9
                                                    + m.clock.nanosec)),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                   history=HistoryPolicy.KEEP_LAST))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    processes: list[benchlib.Process] = []
    try:
        if coordinated:
            processes.append(benchlib.Process('coordinator', [
                benchlib.install_exe('quad_plant', 'lockstep_coordinator'), '--ros-args',
                '-p', f'vehicles:=[{", ".join(names)}]'], env))
        plants = vehicle_processes(env, names, sim_time, coordinated)
        processes += plants
        deadline = time.monotonic() + START_TIMEOUT + 10 * sim_time * count
        while any(p.running() for p in plants if p.name.endswith('plant')):
            if time.monotonic() > deadline:
                raise RuntimeError(f'N={count}: the plants did not finish')
            executor.spin_once(timeout_sec=0.05)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
    finally:
        for process in reversed(processes):
            process.stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if len(arrivals) < 10:
        raise RuntimeError(f'N={count}: only {len(arrivals)} /clock messages')
    cut = len(arrivals) // 10
    (wall0, sim0), (wall1, sim1) = arrivals[cut], arrivals[-cut - 1]
    steps = (sim1 - sim0) * 1e-9 / CONTROL_PERIOD
    return {'vehicles': count, 'coordinated': coordinated, 'rate': count * steps /
            (wall1 - wall0), 'steps_measured': steps, 'wall_s': wall1 - wall0,
            'load': os.getloadavg()[0]}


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
                                      f'load {case["load"]:.1f}'))
    return {'rows': rows, 'details': details}


if __name__ == '__main__':
    benchlib.use_source_tree()
    sys.exit(benchlib.standalone(collect, __doc__.strip().splitlines()[1]))
