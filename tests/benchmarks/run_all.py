"""
Every speed target of the project in one command, each next to its reference in the same run.

Runs, one subprocess each (a crash or a missing peer becomes a row, not a stop):

=====================  ===========================================================
bench_plant.py         RK4 step of our plant (attitude, free flight) vs RotorPy 3.0
bench_controllers.py   fuzzy 3-axis vs scikit-fuzzy; Lyapunov law, controller update
bench_dds.py           lockstep steps/s, realtime 500 Hz latency and missed cycles,
                       bare rclpy ping-pong as the floor
bench_recorder.py      recorder max zero-loss rate; bag analysis vs rosbags
bench_trajectory.py    worst motor-command gap while the controller takes a large trajectory
=====================  ===========================================================

then prints one table (metric, ours, reference, ratio, target, result; ratio = speed of ours
/ speed of the reference, > 1: ours faster), the notes, the machine, and writes the JSON
(default tests/benchmarks/results/latest.json). Exit code 0 even when a target fails (the
table says so); 1 when a benchmark could not run at all.

ROS: every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST on ROS_DOMAIN_ID
base .. base+5 (--domain-base, default $QUAD_BENCH_DOMAIN_BASE or 80).

Usage: python tests/benchmarks/run_all.py [--quick] [--only plant,controllers,dds,recorder]
       [--json PATH] [--domain-base N]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, Optional

import benchlib

HERE = Path(__file__).resolve().parent
DEFAULT_JSON = HERE / 'results' / 'latest.json'
# name, script, domain offset, timeout [s] (full run), what its rows are when it fails
BENCHMARKS = (
    ('plant', 'bench_plant.py', 4, 240.0, ('plant RK4 step', '>= 50x')),
    ('controllers', 'bench_controllers.py', 5, 240.0, ('fuzzy 3-axis evaluation',
                                                       '<= 20 us, >= 300x')),
    ('dds', 'bench_dds.py', 0, 420.0, ('DDS lockstep control steps/s', '>= 1000/s')),
    ('recorder', 'bench_recorder.py', 3, 300.0, ('recorder max zero-loss total rate',
                                                 '>= 10000/s')),
    ('trajectory', 'bench_trajectory.py', 6, 180.0, ('worst command stamp gap, 5000-point '
                                                     'trajectory', '<= 10 ms')),
    ('batched', 'bench_batched.py', 7, 300.0, ('batched closed loop', '>= 3,000,000/s')),
    ('multi_vehicle', 'bench_multi_vehicle_lockstep.py', 8, 300.0,
     ('vehicles in one lockstep', 'info')),
)


def run_one(name: str, script: str, domain: int, timeout: float, quick: bool,
            domain_base: int, workdir: str) -> tuple[Optional[dict[str, Any]], str, float]:
    """Run one benchmark script; return (its JSON or None, error text, wall seconds)."""
    out = os.path.join(workdir, f'{name}.json')
    argv = [sys.executable, str(HERE / script), '--json', out, '--no-table'] + \
        (['--quick'] if quick else [])
    if name == 'dds':
        argv += ['--domain-base', str(domain_base)]
    env = benchlib.ros_env(domain)
    env['PYTHONWARNINGS'] = 'ignore::DeprecationWarning'
    t0 = time.monotonic()
    print(f'== {name}: {script} (ROS_DOMAIN_ID {domain})', flush=True)
    tail: list[str] = []
    proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1,
                            start_new_session=True)

    def relay() -> None:
        for line in proc.stdout:
            print(f'   {line.rstrip()}', flush=True)
            tail.append(line.rstrip())
            del tail[:-30]

    reader = threading.Thread(target=relay, daemon=True)
    reader.start()
    error = ''
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        error = f'timed out after {timeout:g} s'
        # SIGINT first: the benchmark stops the nodes it started; then the whole group.
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
    reader.join(timeout=10.0)
    wall = time.monotonic() - t0
    if not error and (proc.returncode != 0 or not os.path.exists(out)):
        error = f'exit code {proc.returncode}'
    if error:
        return None, f'{error}: ' + ' | '.join(tail[-8:]), wall
    print(f'   ({name}: {wall:.0f} s)', flush=True)
    with open(out, encoding='utf-8') as stream:
        return json.load(stream), '', wall


def main(argv: Optional[list[str]] = None) -> int:
    """Run the benchmarks, print the table, write the JSON."""
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument('--quick', action='store_true', help='short runs (development only)')
    p.add_argument('--only', help='comma-separated subset of: '
                   + ', '.join(b[0] for b in BENCHMARKS))
    p.add_argument('--json', default=str(DEFAULT_JSON), metavar='PATH')
    p.add_argument('--domain-base', type=int,
                   default=int(os.environ.get('QUAD_BENCH_DOMAIN_BASE', '80')))
    a = p.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_DOMAIN_ID'] = str(a.domain_base)
    selected = [b for b in BENCHMARKS if not a.only or b[0] in a.only.split(',')]
    if not selected:
        p.error(f'--only {a.only}: nothing selected')
    started = datetime.datetime.now().astimezone()
    t0 = time.monotonic()
    host = benchlib.machine()
    print(f'machine: {host["nproc"]} CPUs, {host["cpu_model"]}, Python {host["python"]}, '
          f'load average {" ".join(f"{x:.2f}" for x in host["load_average"])}', flush=True)
    rows: list[dict[str, Any]] = []
    results: dict[str, Any] = {}
    failed = False
    with tempfile.TemporaryDirectory(prefix='quad_bench_') as workdir:
        for name, script, offset, timeout, (metric, target) in selected:
            data, error, wall = run_one(name, script, a.domain_base + offset,
                                        timeout / (2 if a.quick else 1), a.quick,
                                        a.domain_base, workdir)
            if data is None:
                failed = True
                print(f'   {name} FAILED: {error}', file=sys.stderr, flush=True)
                rows.append(benchlib.error_row(f'{name}.error', metric,
                                               f'{name} benchmark failed: {error[:400]}',
                                               target))
                results[name] = {'error': error, 'wall_s': wall}
                continue
            rows.extend(data['rows'])
            results[name] = {'wall_s': wall, 'details': data['details']}
    total = time.monotonic() - t0
    host['load_average_end'] = benchlib.machine()['load_average']
    print()
    print(f'Benchmarks ({"quick" if a.quick else "full"} run, {started:%Y-%m-%d %H:%M:%S %Z}); '
          'ratio = speed of ours / speed of the reference (> 1: ours faster)')
    print(benchlib.table(rows))
    text = benchlib.notes(rows)
    if text:
        print('notes:')
        print(text)
    print(f'machine: nproc {host["nproc"]}, CPU {host["cpu_model"]}, Python {host["python"]} '
          f'({host["implementation"]}), {host["platform"]}, RMW {host["rmw"]}')
    print('load average (1, 5, 15 min): start '
          + ' '.join(f'{x:.2f}' for x in host['load_average']) + ', end '
          + ' '.join(f'{x:.2f}' for x in host['load_average_end']))
    counts = {k: sum(1 for r in rows if r['result'] == k) for k in ('PASS', 'FAIL', 'N/A',
                                                                    'ERROR')}
    print(f'result: {counts["PASS"]} pass, {counts["FAIL"]} fail, {counts["N/A"]} n/a, '
          f'{counts["ERROR"]} error; total time {total:.0f} s')
    benchlib.write_json(a.json, {
        'started': started.isoformat(), 'quick': a.quick, 'total_wall_s': total,
        'domain_base': a.domain_base, 'machine': host, 'rows': rows, 'benchmarks': results})
    print(f'JSON written to {Path(a.json).resolve()}')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
