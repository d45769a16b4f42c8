"""
DDS benchmarks of the two nodes, next to a bare rclpy ping-pong measured in the same run.

* lockstep: ``controller_node`` (use_sim_time:=true) and ``plant_node`` (time_mode:=lockstep,
  max_sim_time:=20.0, exit_when_done:=true). Control steps per second = the commands of the
  plant's shutdown line ("plant stopped at t=T s: N commands, ...") that fall between its first
  and last progress lines ("sim time S s of ..."), N (S_last - S_first) / T, over the wall time
  between those two lines (their log stamps): start-up and discovery are left out.
  Target >= 1000/s.
* realtime: the same nodes at 500 Hz (plant time_mode:=realtime, max_sim_time:=30.0); latency
  from the state's stamp to the command that answers it, as the plant measures it (p50, p99,
  max of its shutdown line; /diagnostics latency_*_ms as a cross-check); missed cycles from
  the ``imu`` stamps a probe subscriber receives: every gap > 1.5 periods counts
  round(gap / period) - 1 missed cycles. Target p99 < 2 ms. The probe takes imu raw and
  reads only the stamp, on the LeanExecutor, so that it loads the 2 cores as little as it can.
* both again with the two nodes composed in one ``attitude_sim`` process (same parameters,
  prefixed ``plant:`` / ``controller:``): rows marked "(attitude_sim)".
* floor: a bare rclpy ping-pong, two processes, SingleThreadedExecutor each, reliable depth 10
  like the nodes: sensor_msgs/Imu out, sensor_msgs/JointState (four rotors, as motor_command)
  back with the same stamp. Back-to-back (the next ping leaves when the reply arrives, as in
  lockstep): round trips per second, the floor of the lockstep rate. Paced at 500 Hz by an
  rclpy timer: round-trip p50/p99/max, the floor of the realtime latency. It runs before and
  after the node runs; the floor is the mean of the two. $BENCH_EXECUTOR=lean runs it on the
  nodes' LeanExecutor instead (events: rclpy's EventsExecutor), to compare executors.

Every process gets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID from
--domain-base (default 80): base (ping-pong), base+1 (lockstep), base+2 (realtime).

Usage: python tests/benchmarks/bench_dds.py [--quick] [--json PATH] [--domain-base N]
       python tests/benchmarks/bench_dds.py --profile-lockstep [--sim-time S]
           (cProfile of both nodes in a lockstep run: top costs; not part of run_all)
Internal roles (started by the above): --role ping|pong|probe.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import re
import sys
import tempfile
import time
from typing import Any, Optional

import benchlib

DEFAULT_DOMAIN_BASE = int(os.environ.get('QUAD_BENCH_DOMAIN_BASE', '80'))
PING_TOPIC = 'bench_ping'
PONG_TOPIC = 'bench_pong'
TARGET_LOCKSTEP = 1000.0
TARGET_P99_MS = 2.0
READY = 'BENCH READY'
RESULT = 'BENCH RESULT '

PROGRESS = re.compile(r'^sim time ([0-9.]+) s of ')
_NUM = r'([-+0-9.eEna]+)'
STOPPED = re.compile(
    r'plant stopped at t=([0-9.]+) s: (\d+) commands, (\d+) bad, (\d+) stale, '
    r'(?:\d+ refused, )?(\d+) lockstep '
    rf'timeouts, (\d+) failsafe entries; latency p50 {_NUM} ms p99 {_NUM} ms max {_NUM} ms')


# ============================================================================================
# roles: small rclpy processes
# ============================================================================================
def _qos() -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _executor() -> Any:
    """SingleThreadedExecutor; $BENCH_EXECUTOR=events tries rclpy's EventsExecutor instead."""
    if os.environ.get('BENCH_EXECUTOR') == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if os.environ.get('BENCH_EXECUTOR') == 'lean':
        from quad_msgs_util.ros.lean_executor import LeanExecutor
        return LeanExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def _spin_until_shutdown(executor: Any, keep_going: Any) -> None:
    from rclpy.executors import ExternalShutdownException
    try:
        while keep_going():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def role_pong() -> int:
    """Answer every Imu on bench_ping with a JointState on bench_pong (same stamp)."""
    import rclpy
    from sensor_msgs.msg import Imu, JointState
    rclpy.init()
    node = rclpy.create_node('bench_pong')
    names = ['rotor_1', 'rotor_2', 'rotor_3', 'rotor_4']
    pub = node.create_publisher(JointState, PONG_TOPIC, _qos())

    def on_ping(message: Imu) -> None:
        reply = JointState()
        reply.header.stamp = message.header.stamp
        reply.name = names
        reply.velocity = [message.angular_velocity.x] * 4
        reply.effort = [message.linear_acceleration.z] * 4
        pub.publish(reply)

    node.create_subscription(Imu, PING_TOPIC, on_ping, _qos())
    executor = _executor()
    executor.add_node(node)
    print(READY, flush=True)
    _spin_until_shutdown(executor, rclpy.ok)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_ping(burst_s: float, paced_s: float, rate: float) -> int:
    """Back-to-back round trips for burst_s, then paced at ``rate`` for paced_s; print JSON."""
    import rclpy
    from sensor_msgs.msg import Imu, JointState
    rclpy.init()
    node = rclpy.create_node('bench_ping')
    pub = node.create_publisher(Imu, PING_TOPIC, _qos())
    state: dict[str, Any] = {'seq': 0, 'outstanding': None, 'sent': 0.0, 'mode': 'idle',
                             'rtts': [], 'replies': 0, 'stale': 0, 'resent': 0, 'busy': 0}

    def send() -> None:
        state['seq'] += 1
        message = Imu()
        message.header.stamp.sec = state['seq'] // 1_000_000_000
        message.header.stamp.nanosec = state['seq'] % 1_000_000_000
        message.header.frame_id = 'base_link'
        message.orientation.w = 1.0
        message.angular_velocity.x = 0.001 * state['seq']
        message.linear_acceleration.z = 9.81
        message.orientation_covariance = [0.0] * 9
        state['outstanding'] = state['seq']
        state['sent'] = time.perf_counter()
        pub.publish(message)

    def on_pong(message: JointState) -> None:
        now = time.perf_counter()
        seq = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        if seq != state['outstanding']:
            state['stale'] += 1
            return
        state['outstanding'] = None
        state['replies'] += 1
        if state['mode'] in ('burst', 'paced'):
            state['rtts'].append(now - state['sent'])
        if state['mode'] in ('burst', 'warmup'):
            send()

    def on_timer() -> None:
        if state['mode'] != 'paced':
            return
        if state['outstanding'] is not None:
            state['busy'] += 1  # the previous round trip is still out: a skipped period
            return
        send()

    sub = node.create_subscription(JointState, PONG_TOPIC, on_pong, _qos())
    executor = _executor()
    executor.add_node(node)
    result: dict[str, Any] = {}
    from rclpy.executors import ExternalShutdownException
    try:
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError('the pong process was not discovered within 30 s')
        time.sleep(0.2)

        def run_phase(mode: str, seconds: float) -> tuple[float, int]:
            state['mode'], state['rtts'] = mode, []
            replies0 = state['replies']
            # The timer exists only while pacing: a bare back-to-back loop has no timer.
            timer = node.create_timer(1.0 / rate, on_timer) if mode == 'paced' else None
            state['wall0'] = time.time()
            t0 = time.monotonic()
            if mode in ('burst', 'warmup') and state['outstanding'] is None:
                send()
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.05)
                if state['outstanding'] is not None and \
                        time.perf_counter() - state['sent'] > 0.5:
                    state['resent'] += 1
                    send()
            state['mode'] = 'idle'
            elapsed = time.monotonic() - t0
            state['wall1'] = time.time()
            if timer is not None:
                node.destroy_timer(timer)
            # let the last reply of the phase in, not counted
            end = time.monotonic() + 0.5
            while state['outstanding'] is not None and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            state['outstanding'] = None
            return elapsed, state['replies'] - replies0

        run_phase('warmup', 1.0)
        elapsed, replies = run_phase('burst', burst_s)
        burst = sorted(state['rtts'])
        result['burst'] = {'seconds': elapsed, 'round_trips': len(burst),
                           'wall_window': [state['wall0'], state['wall1']],
                           'round_trips_per_s': len(burst) / elapsed,
                           **_stats_ms(burst)}
        state['busy'] = 0
        elapsed, replies = run_phase('paced', paced_s)
        paced = sorted(state['rtts'])
        result['paced'] = {'seconds': elapsed, 'rate_hz': rate, 'round_trips': len(paced),
                           'skipped_periods': state['busy'], **_stats_ms(paced)}
        result['stale_replies'] = state['stale']
        result['resent'] = state['resent']
    except (KeyboardInterrupt, ExternalShutdownException):
        result['error'] = 'interrupted'
    except RuntimeError as error:
        result['error'] = str(error)
    print(RESULT + json.dumps(result), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if 'error' not in result else 1


def _stats_ms(ordered: list[float]) -> dict[str, Optional[float]]:
    def ms(x: float) -> Optional[float]:
        return None if math.isnan(x) else x * 1e3
    return {'p50_ms': ms(benchlib.percentile(ordered, 0.5)),
            'p99_ms': ms(benchlib.percentile(ordered, 0.99)),
            'max_ms': ms(ordered[-1]) if ordered else None}


def role_probe(period: float, idle_s: float, max_s: float) -> int:
    """
    Record imu stamps and the plant's /diagnostics until the plant goes quiet; print JSON.

    The probe must not load the machine it measures: it takes imu raw (serialized CDR) and
    reads only the stamp, and it runs on the nodes' LeanExecutor.
    """
    import struct

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from quad_msgs_util.ros.lean_executor import LeanExecutor
    from sensor_msgs.msg import Imu
    rclpy.init()
    node = rclpy.create_node('bench_probe')
    stamps: list[int] = []
    arrivals: list[float] = []
    diagnostics: dict[str, dict[str, str]] = {'plant': {}, 'controller': {}}
    # CDR: 4-byte encapsulation header (little endian here), then header.stamp sec, nanosec.
    stamp_of = struct.Struct('<iI').unpack_from

    def on_imu(serialized: bytes) -> None:
        sec, nanosec = stamp_of(serialized, 4)
        stamps.append(sec * 1_000_000_000 + nanosec)
        arrivals.append(time.monotonic())

    def on_diagnostics(message: DiagnosticArray) -> None:
        for status in message.status:
            for kind in ('plant', 'controller'):
                if status.name.endswith(f': {kind}'):
                    diagnostics[kind] = {kv.key: kv.value for kv in status.values}

    node.create_subscription(Imu, 'imu', on_imu, _qos(), raw=True)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, _qos())
    executor = LeanExecutor()
    executor.add_node(node)
    print(READY, flush=True)
    t0 = time.monotonic()

    def keep_going() -> bool:
        now = time.monotonic()
        if now - t0 > max_s:
            return False
        return not arrivals or now - arrivals[-1] < idle_s

    _spin_until_shutdown(executor, keep_going)
    result = imu_gap_stats(stamps, period)
    result['plant_diagnostics'] = diagnostics['plant']
    result['controller_diagnostics'] = diagnostics['controller']
    print(RESULT + json.dumps(result), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def imu_gap_stats(stamps: list[int], period: float) -> dict[str, Any]:
    """Missed cycles from message stamps [ns]: gaps > 1.5 periods, round(gap/period) - 1 each."""
    out: dict[str, Any] = {'received': len(stamps), 'period_s': period}
    if len(stamps) < 2:
        return out | {'missed_cycles': None}
    gaps = [(b - a) * 1e-9 for a, b in zip(stamps, stamps[1:])]
    long_gaps = [g for g in gaps if g > 1.5 * period]
    span = (stamps[-1] - stamps[0]) * 1e-9
    expected = round(span / period) + 1
    return out | {
        'first_stamp_s': stamps[0] * 1e-9, 'last_stamp_s': stamps[-1] * 1e-9,
        'span_s': span, 'expected': expected, 'deficit': expected - len(stamps),
        'gaps_over_1_5_periods': len(long_gaps),
        'missed_cycles': sum(round(g / period) - 1 for g in long_gaps),
        'max_gap_ms': max(gaps) * 1e3, 'non_increasing': sum(1 for g in gaps if g <= 0.0),
    }


# ============================================================================================
# orchestration
# ============================================================================================
def _this(*args: str) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), *args]


def _result_of(process: benchlib.Process) -> dict[str, Any]:
    for line in reversed(process.text().splitlines()):
        if line.startswith(RESULT):
            return json.loads(line[len(RESULT):])
    return {'error': f'{process.name}: no result (exit {process.proc.poll()}):\n'
                     + process.text()[-2000:]}


def run_pingpong(domain: int, burst_s: float, paced_s: float, rate: float) -> dict[str, Any]:
    """Measure the bare rclpy floor; return the ping process's result."""
    env = benchlib.ros_env(domain)
    pong = benchlib.Process('pong', _this('--role', 'pong'), env)
    ping = None
    try:
        if pong.wait_for_line(READY, 30.0) is None:
            return {'error': 'pong did not start:\n' + pong.text()[-2000:]}
        ping = benchlib.Process('ping', _this('--role', 'ping', '--burst', str(burst_s),
                                              '--paced', str(paced_s), '--rate', str(rate)),
                                env)
        if ping.wait(burst_s + paced_s + 60.0) is None:
            ping.stop()
        result = _result_of(ping)
        burst = result.get('burst')
        if burst and burst['round_trips']:
            w0, w1 = burst['wall_window']
            burst['cpu_us_per_round_trip'] = {
                name: (1e6 * cpu / burst['round_trips'] if cpu is not None else None)
                for name, cpu in (('ping', ping.cpu_between(w0, w1)),
                                  ('pong', pong.cpu_between(w0, w1)))}
        return result
    finally:
        if ping is not None:
            ping.stop()
        pong.stop()


def _parse_plant(text: str) -> dict[str, Any]:
    """Progress lines (wall, sim), the shutdown line, and warnings of a plant log."""
    out: dict[str, Any] = {'progress': []}
    for wall, name, message in benchlib.log_records(text):
        if name != 'plant':
            continue
        match = PROGRESS.match(message)
        if match:
            out['progress'].append((wall, float(match[1])))
        match = STOPPED.search(message)
        if match:
            keys = ('t_stop', 'commands', 'bad', 'stale', 'lockstep_timeouts',
                    'failsafe_entries', 'latency_p50_ms', 'latency_p99_ms', 'latency_max_ms')
            out['stopped'] = {k: (int(v) if k in ('commands', 'bad', 'stale',
                                                  'lockstep_timeouts', 'failsafe_entries')
                                  else float(v)) for k, v in zip(keys, match.groups())}
            out['stopped_wall'] = wall
        if message.startswith('vehicle '):
            out['started_wall'] = wall
    return out


def _node_cmd(package: str, exe: str, params: dict[str, Any],
              profile: Optional[str] = None) -> list[str]:
    argv = [benchlib.install_exe(package, exe), '--ros-args']
    for key, value in params.items():
        argv += ['-p', f'{key}:={value}']
    if profile:
        argv = [sys.executable, '-m', 'cProfile', '-o', profile] + argv
    return argv


def _start_controller(env: dict[str, str], params: dict[str, Any],
                      profile: Optional[str] = None) -> benchlib.Process:
    ctl = benchlib.Process('controller', _node_cmd('quad_control', 'controller_node', params,
                                                   profile), env)
    if ctl.wait_for_line(r'\[controller\]: controller ', 60.0) is None:
        text = ctl.text()
        ctl.stop()
        raise RuntimeError('controller_node did not start:\n' + text[-2000:])
    return ctl


def _start_sim(env: dict[str, str], plant_params: dict[str, Any],
               controller_params: dict[str, Any]) -> benchlib.Process:
    """One ``attitude_sim`` process: both nodes, parameters prefixed with the node name."""
    params = {f'plant:{k}': v for k, v in plant_params.items()}
    params.update({f'controller:{k}': v for k, v in controller_params.items()})
    return benchlib.Process('attitude_sim', _node_cmd('quad_control', 'attitude_sim', params),
                            env)


def run_lockstep(domain: int, sim_time: float, profile_dir: Optional[str] = None,
                 controller_params: Optional[dict[str, Any]] = None,
                 composed: bool = False) -> dict[str, Any]:
    """One lockstep run; control steps per second between the first and last progress line."""
    env = benchlib.ros_env(domain)
    prof = (lambda name: os.path.join(profile_dir, f'{name}.prof')) if profile_dir else \
        (lambda name: None)
    controller_params = controller_params or {'use_sim_time': 'true'}
    plant_params = {'time_mode': 'lockstep', 'max_sim_time': sim_time, 'exit_when_done': 'true'}
    if composed:
        ctl = plant = _start_sim(env, plant_params, controller_params)
    else:
        ctl = _start_controller(env, controller_params, prof('controller'))
        plant = None
    try:
        if not composed:
            plant = benchlib.Process('plant', _node_cmd('quad_plant', 'plant_node',
                                                        plant_params, prof('plant')), env)
        code = plant.wait(timeout=max(120.0, 20 * sim_time))
        if code is None:
            plant.stop()
        plant_text = plant.text()
    finally:
        if plant is not None:
            plant.stop()
        ctl.stop()
    parsed = _parse_plant(plant_text)
    out: dict[str, Any] = {'sim_time_s': sim_time, 'plant_exit': plant.proc.returncode,
                           'controller_exit': ctl.proc.returncode, **parsed}
    stopped = parsed.get('stopped')
    progress = parsed['progress']
    if stopped is None or stopped['commands'] == 0:
        out['error'] = 'no "plant stopped" line with commands:\n' + plant_text[-2000:]
        return out
    per_sim_s = stopped['commands'] / stopped['t_stop']
    if len(progress) >= 2 and progress[-1][0] > progress[0][0]:
        (w0, s0), (w1, s1) = progress[0], progress[-1]
        out['method'] = 'progress lines'
        out['wall_s'] = w1 - w0
        out['steps'] = per_sim_s * (s1 - s0)
    else:  # a run too short for two progress lines: whole run, start-up included
        out['method'] = 'whole run (fewer than two progress lines)'
        out['wall_s'] = parsed['stopped_wall'] - parsed.get('started_wall', 0.0)
        out['steps'] = stopped['commands']
    out['steps_per_s'] = out['steps'] / out['wall_s']
    out['real_time_factor'] = out['steps_per_s'] / per_sim_s
    if len(progress) >= 3:
        # CPU per control step of each node, from its /proc samples between the first and the
        # second-to-last progress line (the process is still sampled there).
        (w0, s0), (w1, s1) = progress[0], progress[-2]
        steps = per_sim_s * (s1 - s0)
        processes = (plant,) if composed else (plant, ctl)
        out['cpu_us_per_step'] = {
            p.name: (1e6 * cpu / steps if cpu is not None else None)
            for p, cpu in ((p, p.cpu_between(w0, w1)) for p in processes)}
    return out


def run_realtime(domain: int, duration: float, rate: float,
                 composed: bool = False) -> dict[str, Any]:
    """One realtime run at ``rate``: plant latency line, probe gaps, plant diagnostics."""
    env = benchlib.ros_env(domain)
    ctl = None if composed else _start_controller(env, {})
    probe = plant = None
    try:
        probe = benchlib.Process('probe', _this('--role', 'probe', '--period', str(1.0 / rate),
                                                '--max', str(duration + 60.0)), env)
        if probe.wait_for_line(READY, 30.0) is None:
            raise RuntimeError('probe did not start:\n' + probe.text()[-2000:])
        params = {'time_mode': 'realtime', 'publish_rate': rate, 'max_sim_time': duration,
                  'exit_when_done': 'true'}
        if composed:
            plant = ctl = _start_sim(env, params, {})
        else:
            plant = benchlib.Process('plant', _node_cmd('quad_plant', 'plant_node', params),
                                     env)
        if plant.wait(timeout=duration + 60.0) is None:
            plant.stop()
        if probe.wait(timeout=15.0) is None:
            probe.stop()
        probe_result = _result_of(probe)
        plant_text = plant.text()
    finally:
        for process in (plant, probe, ctl):
            if process is not None:
                process.stop()
    parsed = _parse_plant(plant_text)
    out = {'duration_s': duration, 'rate_hz': rate, 'plant_exit': plant.proc.returncode,
           'controller_exit': ctl.proc.returncode, **parsed, 'probe': probe_result}
    if 'stopped' not in parsed:
        out['error'] = 'no "plant stopped" line:\n' + plant_text[-2000:]
    elif 'first_stamp_s' in probe_result and 'started_wall' in parsed:
        # The plant publishes from its start; subscribers see it once discovery is done.
        out['probe_first_message_after_plant_start_s'] = (probe_result['first_stamp_s']
                                                          - parsed['started_wall'])
        out['plant_commands_per_probe_state'] = (parsed['stopped']['commands']
                                                 / max(probe_result['received'], 1))
    return out


def profile_lockstep(domain: int, sim_time: float, top: int = 25) -> dict[str, Any]:
    """Run lockstep with both nodes under cProfile; print the top costs of each."""
    import pstats
    with tempfile.TemporaryDirectory() as tmp:
        result = run_lockstep(domain, sim_time, profile_dir=tmp)
        print(f'lockstep under cProfile: {result.get("steps_per_s", float("nan")):.0f} '
              f'steps/s (profiling slows it)')
        for name in ('plant', 'controller'):
            path = os.path.join(tmp, f'{name}.prof')
            if not os.path.exists(path):
                print(f'{name}: no profile written')
                continue
            for key in ('tottime', 'cumulative'):
                print(f'\n===== {name}: top {top} by {key} =====')
                pstats.Stats(path).strip_dirs().sort_stats(key).print_stats(top)
    return result


def _mean(*values: Optional[float]) -> Optional[float]:
    good = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return sum(good) / len(good) if good else None


def _lockstep_rows(key: str, where: str, lockstep: dict[str, Any], sim_time: float,
                   floor_rate: Optional[float], floor_cpu: dict[str, Optional[float]]
                   ) -> list[dict[str, Any]]:
    """Rows of one lockstep run (``where``: which processes ran the nodes)."""
    metric = f'DDS lockstep control steps/s ({where})'
    if 'steps_per_s' not in lockstep:
        return [benchlib.error_row(f'dds.{key}lockstep_steps_per_s', metric,
                                   lockstep.get('error', '?')[:300], target='>= 1000/s')]
    st = lockstep['stopped']
    rows = [benchlib.row(
        f'dds.{key}lockstep_steps_per_s', metric, '/s', lockstep['steps_per_s'], floor_rate,
        'ping-pong', lower_is_better=False, target='>= 1000/s',
        check=lambda ours, _r: ours >= TARGET_LOCKSTEP,
        note=(f'{sim_time:g} s simulated, {st["commands"]} commands, '
              f'{st["lockstep_timeouts"]} lockstep timeouts, real-time factor '
              f'{lockstep["real_time_factor"]:.2f}; plant-measured step round trip p50 '
              f'{st["latency_p50_ms"]:.2f} ms p99 {st["latency_p99_ms"]:.2f} ms'))]
    cpu = lockstep.get('cpu_us_per_step') or {}
    if cpu and None not in cpu.values():
        ref_cpu = (floor_cpu['ping'] + floor_cpu['pong']
                   if None not in floor_cpu.values() else None)
        rows.append(benchlib.row(
            f'dds.{key}lockstep_cpu_us_per_step', f'DDS lockstep CPU per step ({where})', 'us',
            sum(cpu.values()), ref_cpu, 'ping-pong', lower_is_better=True,
            note=(' + '.join(f'{name} {us:.0f} us' for name, us in cpu.items())
                  + ' of CPU (user + system, /proc) per control step; reference: ping + pong '
                  'CPU per round trip. Less sensitive to other load than steps/s')))
    return rows


def _realtime_rows(key: str, where: str, realtime: dict[str, Any], duration: float,
                   rate: float, floor: dict[str, Optional[float]]) -> list[dict[str, Any]]:
    """Rows of one realtime run (``where``: which processes ran the nodes)."""
    stopped = realtime.get('stopped')
    probe = realtime.get('probe', {})
    label = f'DDS realtime {rate:g} Hz latency'
    rows = []
    if not stopped:
        return [benchlib.error_row(f'dds.{key}realtime_latency_p99_ms', f'{label} p99 ({where})',
                                   realtime.get('error', '?')[:300], target='< 2 ms')]
    diagnostics = probe.get('plant_diagnostics', {})
    for field, target in (('p50', ''), ('p99', '< 2 ms'), ('max', '')):
        rows.append(benchlib.row(
            f'dds.{key}realtime_latency_{field}_ms', f'{label} {field} ({where})', 'ms',
            stopped[f'latency_{field}_ms'], floor[f'{field}_ms'], 'ping-pong@500Hz',
            lower_is_better=True, target=target,
            check=(lambda ours, _r: ours < TARGET_P99_MS) if target else None,
            note=(f'{stopped["commands"]} commands in {duration:g} s (first state seen '
                  f'{realtime.get("probe_first_message_after_plant_start_s", 0):.1f} s after '
                  f'the plant started: discovery), {stopped["failsafe_entries"]} failsafe '
                  f'entries (start-up), /diagnostics at the end: p50 '
                  f'{diagnostics.get("latency_p50_ms", "?")} p99 '
                  f'{diagnostics.get("latency_p99_ms", "?")} ms') if field == 'p50' else ''))
    if probe.get('missed_cycles') is None:
        rows.append(benchlib.error_row(f'dds.{key}realtime_missed_cycles',
                                       f'DDS realtime {rate:g} Hz missed cycles ({where})',
                                       str(probe.get('error', 'no probe result'))[:300]))
        return rows
    rows.append(benchlib.row(
        f'dds.{key}realtime_missed_cycles', f'DDS realtime {rate:g} Hz missed cycles ({where})',
        '', max(probe['deficit'], 0),
        note=(f'imu stamps at a probe: {probe["received"]} received of {probe["expected"]} '
              f'expected over {probe["span_s"]:.1f} s (first to last stamp); '
              f'{probe["missed_cycles"]} cycles missing by the gaps > 1.5 periods (a late '
              f'tick also counts), largest gap {probe["max_gap_ms"]:.1f} ms')))
    rows.append(benchlib.row(
        f'dds.{key}realtime_late_cycles',
        f'DDS realtime {rate:g} Hz gaps > 1.5 periods ({where})', '',
        probe['gaps_over_1_5_periods']))
    return rows


def collect(quick: bool = False, domain_base: int = DEFAULT_DOMAIN_BASE) -> dict[str, Any]:
    """Ping-pong, lockstep, realtime, ping-pong; return rows and details."""
    burst_s, paced_s = (2.0, 3.0) if quick else (4.0, 6.0)
    sim_time = 5.0 if quick else 20.0
    duration = 8.0 if quick else 30.0
    rate = 500.0
    details: dict[str, Any] = {'domains': {'pingpong': domain_base,
                                           'lockstep': domain_base + 1,
                                           'realtime': domain_base + 2}}

    def guarded(label: str, fn: Any, *args: Any) -> dict[str, Any]:
        print(f'  dds: {label} ...', flush=True)
        t0 = time.monotonic()
        try:
            out = fn(*args)
        except Exception as error:  # noqa: BLE001 - one failed run must not hide the others
            out = {'error': f'{type(error).__name__}: {error}'}
        out['bench_wall_s'] = time.monotonic() - t0
        if 'error' in out:
            print(f'  dds: {label} failed: {out["error"][:500]}', file=sys.stderr, flush=True)
        return out

    ping_a = guarded('ping-pong (before)', run_pingpong, domain_base, burst_s, paced_s, rate)
    runs = {}
    for key, composed in (('', False), ('sim_', True)):
        runs[key] = (guarded(f'lockstep{" attitude_sim" if composed else ""}', run_lockstep,
                             domain_base + 1, sim_time, None, None, composed),
                     guarded(f'realtime{" attitude_sim" if composed else ""}', run_realtime,
                             domain_base + 2, duration, rate, composed))
    ping_b = guarded('ping-pong (after)', run_pingpong, domain_base, burst_s, paced_s, rate)
    details.update({'pingpong_before': ping_a, 'pingpong_after': ping_b,
                    'lockstep': runs[''][0], 'realtime': runs[''][1],
                    'attitude_sim_lockstep': runs['sim_'][0],
                    'attitude_sim_realtime': runs['sim_'][1]})

    def ping(key: str, field: str) -> Optional[float]:
        return _mean(*(p.get(key, {}).get(field) for p in (ping_a, ping_b)))

    floor_rate = ping('burst', 'round_trips_per_s')
    floor_cpu = {k: _mean(*(p.get('burst', {}).get('cpu_us_per_round_trip', {}).get(k)
                            for p in (ping_a, ping_b))) for k in ('ping', 'pong')}
    floor = {f: ping('paced', f) for f in ('p50_ms', 'p99_ms', 'max_ms')}
    details['floor'] = {'round_trips_per_s': floor_rate, 'cpu_us_per_round_trip': floor_cpu,
                        **{f'paced_{k}': v for k, v in floor.items()}}
    rows = []
    for key, where in (('', 'plant + controller'), ('sim_', 'attitude_sim')):
        lockstep, realtime = runs[key]
        rows += _lockstep_rows(key, where, lockstep, sim_time, floor_rate, floor_cpu)
        rows += _realtime_rows(key, where, realtime, duration, rate, floor)
    return {'rows': rows, 'details': details}


def main(argv: Optional[list[str]] = None) -> int:
    """CLI: the benchmark, the profile, or one internal role."""
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument('--quick', action='store_true')
    p.add_argument('--json', metavar='PATH')
    p.add_argument('--no-table', action='store_true')
    p.add_argument('--domain-base', type=int, default=DEFAULT_DOMAIN_BASE)
    p.add_argument('--profile-lockstep', action='store_true')
    p.add_argument('--sim-time', type=float, default=10.0, help='with --profile-lockstep')
    p.add_argument('--role', choices=('ping', 'pong', 'probe'), help=argparse.SUPPRESS)
    p.add_argument('--burst', type=float, default=4.0, help=argparse.SUPPRESS)
    p.add_argument('--paced', type=float, default=6.0, help=argparse.SUPPRESS)
    p.add_argument('--rate', type=float, default=500.0, help=argparse.SUPPRESS)
    p.add_argument('--period', type=float, default=0.002, help=argparse.SUPPRESS)
    p.add_argument('--idle', type=float, default=1.5, help=argparse.SUPPRESS)
    p.add_argument('--max', type=float, default=120.0, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.role == 'pong':
        return role_pong()
    if a.role == 'ping':
        return role_ping(a.burst, a.paced, a.rate)
    if a.role == 'probe':
        return role_probe(a.period, a.idle, a.max)
    if a.profile_lockstep:
        profile_lockstep(a.domain_base + 1, a.sim_time)
        return 0
    return benchlib.standalone(lambda quick: collect(quick, a.domain_base),
                               __doc__.strip().splitlines()[0],
                               ['--quick'] * a.quick + (['--json', a.json] if a.json else [])
                               + ['--no-table'] * a.no_table)


if __name__ == '__main__':
    sys.exit(main())
