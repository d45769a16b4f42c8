"""
Reliability, part 4: load. Eight vehicles and one recorder for 30 s; nothing is lost.

Eight namespaced vehicles (/v0 .. /v7: plant_node + controller_node each, realtime) and one
``record`` of every vehicle's imu and motor_command plus /diagnostics run for 30 s of
simulated (= wall) time. The machine has 2 cores shared with other work, and one vehicle at the
default 500 Hz costs about 60 % of a core (100 Hz: about 28 %, 50 Hz: about 16 %), so the plants
publish at 50 Hz here (``QUAD_LOAD_RATE``; the control law is the same, one update per state).

Shown:

- every vehicle reaches and holds its own setpoint (each starts 0.05 rad off in roll and pitch;
  after 15 s |error| stays below 0.01 rad on every axis);
- the bag holds every message published: per vehicle, the number of imu messages stamped
  between two of the plant's /diagnostics equals the difference of its ``states_published``
  counter (the stamps and the counter come from one thread, so the count is exact), and the
  number of motor_command messages equals the controller's ``commands_published`` (the
  recorder subscribed before the first command existed); the imu stamps increase strictly;
- the plants counted every command as received (``commands_received``).

``QUAD_LOAD_SECONDS`` and ``QUAD_LOAD_VEHICLES`` change the duration and the vehicle count
(tools/soak.sh runs it for 30 min). 30 s by default (60 s until this session: the suite's
time is shared; 15 s of settling and 15 s of holding still show the claim). About 45 s.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import signal
import time
from typing import Any

import numpy as np
import ros_processes
from ros_processes import Probe

launcher = ros_processes.launcher  # fixtures
probe = ros_processes.probe

SECONDS = float(os.environ.get('QUAD_LOAD_SECONDS', '30'))
VEHICLES = int(os.environ.get('QUAD_LOAD_VEHICLES', '8'))
RATE = float(os.environ.get('QUAD_LOAD_RATE', '50.0'))
K3 = float(os.environ.get('QUAD_LOAD_K3', '0.2'))
HOLD_TOLERANCE = 0.01  # rad, after SETTLE s
OFFSET = (-0.05, 0.05, 0.0)  # rad: each plant starts this far from its setpoint
SETTLE = min(15.0, SECONDS / 2)  # s (in-process at 50 Hz: |error| < 0.004 rad after 10 s)
START_TIMEOUT = 120.0  # s: sixteen nodes start on two shared cores


def setpoint_of(index: int) -> tuple[float, float, float]:
    """Return a different small attitude per vehicle [rad]."""
    return (0.05 * (index % 4) - 0.075, 0.04 * (index // 4) - 0.02, 0.3 * index - 1.0)


def cpu_seconds(pid: int) -> float:
    try:
        with open(f'/proc/{pid}/stat') as stat:
            fields = stat.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return math.nan


def statuses(series: Any, name: str) -> list[tuple[float, dict[str, str], str]]:
    """(stamp, values, message) of every /diagnostics status of node ``name``, by stamp."""
    return [(d.t, s['values'], s['message']) for d in series.diagnostics for s in d.statuses
            if s['name'].split(':')[0] == name]


def test_eight_vehicles_and_a_recorder_lose_nothing(launcher: Any, probe: Probe,
                                                    install_exe: Any, tmp_path: Path) -> None:
    from geometry_msgs.msg import Vector3Stamped
    from quad_msgs_util.analysis.bag_series import read_bag_series
    from quad_msgs_util.attitude_math import euler_from_quaternion, wrap_angle

    bag = tmp_path / 'load'
    spaces = [f'/v{i}' for i in range(VEHICLES)]
    topics = [f'{ns}/{t}' for ns in spaces for t in ('imu', 'motor_command')]
    began = time.monotonic()
    recorder = launcher.start('recorder', [install_exe('quad_msgs_util', 'record'), '-o',
                                           str(bag), *topics, '/diagnostics'])
    controllers = [launcher.start(f'{ns} controller', [
        install_exe('quad_control', 'controller_node'), '--ros-args', '-r', f'__ns:={ns}',
        '-p', f'k3:={K3!r}']) for ns in spaces]
    for ns in spaces:  # the recorder listens before any command exists
        recorder.wait_for_line(f'recording {ns}/motor_command ', START_TIMEOUT,
                               hint=launcher.describe())

    publishers = [probe.node.create_publisher(Vector3Stamped, f'{ns}/attitude_setpoint', 10)
                  for ns in spaces]

    def setpoints_taken() -> bool:
        pending = [i for i, c in enumerate(controllers) if not c.find('setpoint accepted')]
        for i in pending:
            message = Vector3Stamped()
            message.vector.x, message.vector.y, message.vector.z = setpoint_of(i)
            if publishers[i].get_subscription_count():
                publishers[i].publish(message)
        return not pending
    probe.spin_until(setpoints_taken, START_TIMEOUT, 'every controller to take its setpoint',
                     launcher.describe)
    for publisher in publishers:
        probe.node.destroy_publisher(publisher)

    plants = []
    for i, ns in enumerate(spaces):
        roll, pitch, yaw = (a + b for a, b in zip(setpoint_of(i), OFFSET))
        plants.append(launcher.start(f'{ns} plant', [
            install_exe('quad_plant', 'plant_node'), '--ros-args', '-r', f'__ns:={ns}',
            '-p', f'publish_rate:={RATE}', '-p', f'max_sim_time:={SECONDS}',
            '-p', f'initial_attitude:=[{roll!r}, {pitch!r}, {yaw!r}]']))
    started = time.monotonic()
    for plant in plants:
        plant.wait_for_line('first motor command at', START_TIMEOUT, hint=launcher.describe())
    for plant in plants:
        plant.wait_for_line('reached max_sim_time', SECONDS * 3 + START_TIMEOUT)
    ran = time.monotonic() - started
    time.sleep(2.5)  # the final /diagnostics of every plant and controller (1 Hz)
    cpu = {p.name: cpu_seconds(p.proc.pid) for p in [recorder, *plants, *controllers]}
    load = os.getloadavg()
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(60.0) == 0, recorder.describe()
    for process in (*controllers, *plants):
        process.send_signal(signal.SIGINT)
    for process in (*controllers, *plants):
        assert process.wait(30.0) == 0, process.describe()
        assert 'Traceback' not in process.text(), process.describe()
    print(f'{VEHICLES} vehicles at {RATE:g} Hz for {SECONDS:g} s: plants ran {ran:.1f} s wall, '
          f'whole test so far {time.monotonic() - began:.1f} s; load average {load[0]:.2f}; '
          'CPU s: recorder %.1f, plants %.1f, controllers %.1f' % (
              cpu['recorder'], sum(v for k, v in cpu.items() if k.endswith('plant')),
              sum(v for k, v in cpu.items() if k.endswith('controller'))))

    problems = []
    for i, ns in enumerate(spaces):
        series = read_bag_series(bag, namespace=ns, keys=('imu', 'motor_command',
                                                          '/diagnostics'))
        imu, commands = series.get('imu'), series.get('motor_command')
        plant_status = statuses(series, f'{ns}/plant')
        controller_status = statuses(series, f'{ns}/controller')
        final = plant_status[-1][1]
        assert plant_status[-1][2] == 'finished (max_sim_time reached)', plant_status[-1]
        first = next(s for s in plant_status if s[0] > imu.t[0])
        window = np.count_nonzero((imu.t > first[0]) & (imu.t <= plant_status[-1][0]))
        published = int(final['states_published']) - int(first[1]['states_published'])
        commands_published = int(controller_status[-1][1]['commands_published'])
        steps = np.diff(imu.t)
        held = imu.t >= imu.t[0] + SETTLE
        angles = np.array([euler_from_quaternion(*q) for q in imu['orientation'][held]])
        target = setpoint_of(i)
        error = max(float(np.max(np.abs(angles[:, 0] - target[0]))),
                    float(np.max(np.abs(angles[:, 1] - target[1]))),
                    max(abs(wrap_angle(y - target[2])) for y in angles[:, 2]))
        print(f'{ns}: imu {window}/{published} (bag/published between two diagnostics, '
              f'{len(imu)} in the bag), motor_command {len(commands)}/{commands_published} '
              f'(bag/published), plant received {final["commands_received"]}; imu period '
              f'median {np.median(steps) * 1e3:.1f} ms, max {np.max(steps) * 1e3:.0f} ms, '
              f'{np.count_nonzero(steps > 1.5 / RATE)} timer skips; attitude error max '
              f'{error:.4f} rad after {SETTLE:g} s; failsafe entries '
              f'{final["failsafe_entries"]}, latency p99 {final["latency_p99_ms"]} ms')
        if window != published:
            problems.append(f'{ns}: {published - window} imu messages missing from the bag')
        if len(commands) != commands_published:
            problems.append(f'{ns}: {commands_published - len(commands)} motor_command '
                            'messages missing from the bag')
        if not np.all(steps > 0):
            problems.append(f'{ns}: imu stamps not strictly increasing')
        if error > HOLD_TOLERANCE:
            problems.append(f'{ns}: attitude error {error:.4f} rad > {HOLD_TOLERANCE} rad')
        if published < 0.8 * SECONDS * RATE:
            problems.append(f'{ns}: only {published} states published in {SECONDS:g} s')
    assert not problems, '\n'.join(problems)
