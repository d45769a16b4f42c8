"""
Reliability, part 3: a 2 s network cut between plant and controller, and the recovery.

The test builds two network namespaces joined by a veth pair (addresses in 10.200.x.0/30
inside the namespaces only, loopback up; nothing touches the host's own interfaces):

    [ns P: plant_node + record]  veth P -- veth C  [ns C: controller_node]

Discovery stays ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST with ROS_STATIC_PEERS = the other
namespace's veth address (unicast only, no multicast route needed; the test's own ROS_DOMAIN_ID).
The processes opt out of the Fast DDS profile that confines every other test to shared memory
and loopback (``dds_profile.unconfined``): this test needs DDS over the veth link.
It cuts the link (``ip link set ... down``) for 2 s and restores it. Shown:

- the plant's failsafe fires (log and /diagnostics WARN) and the controller reports the state
  stale, each within its timeout of the cut;
- both recover on their own when the link is back (no restart): the plant releases the failsafe,
  the controller commands again;
- the bag recorded in the plant's namespace shows it: a gap in motor_command of about the cut,
  IMU without a gap, the plant's diagnostics OK -> WARN (failsafe) -> OK; the controller's
  WARN (stale) status is delivered after the link is back (reliable QoS).

Needs root and iproute2 (``ip``); skipped otherwise. Namespaces are deleted in ``finally``.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import shutil
import signal
import time
from typing import Any

import dds_profile
import numpy as np
import pytest
import ros_processes
from veth_namespaces import ip, VethNamespaces

launcher = ros_processes.launcher  # fixture

CUT = 2.0  # s the link is down
RATE = 100.0  # Hz plant publish rate
START_TIMEOUT = 60.0


def log_time(line: str) -> float:
    """Wall time [s] of a ROS log line ``[INFO] [1797063307.749687560] [node]: ...``."""
    match = re.search(r'\[(\d+\.\d+)\]', line)
    assert match, line
    return float(match.group(1))


class VethPair(VethNamespaces):
    """Two network namespaces joined by a veth pair; ``cut``/``restore`` the link."""

    def __init__(self) -> None:
        super().__init__(('qrel{tag}p', 'qrel{tag}c'), ('qr{tag}p', 'qr{tag}c'), '10.200.0')
        self.plant_ns, self.controller_ns = self.namespaces
        self.plant_if, self.controller_if = self.interfaces
        self.plant_ip, self.controller_ip = self.addresses

    def cut(self) -> None:
        ip('-n', self.plant_ns, 'link', 'set', self.plant_if, 'down')

    def restore(self) -> None:
        ip('-n', self.plant_ns, 'link', 'set', self.plant_if, 'up')

    def argv(self, ns: str, argv: list[str]) -> list[str]:
        return ['ip', 'netns', 'exec', ns, *argv]


def test_network_cut_failsafes_fire_and_recover(launcher: Any, ros_env: dict[str, str],
                                                install_exe: Any, tmp_path: Path) -> None:
    if os.geteuid() != 0 or shutil.which('ip') is None:
        pytest.skip('needs root and iproute2 (ip netns, veth)')
    from quad_msgs_util.analysis.bag_series import read_bag_series
    bag = tmp_path / 'netcut'
    link = VethPair()
    try:
        link.create()
        network = dds_profile.unconfined(ros_env)  # DDS must cross the veth link
        env_p = dict(network, ROS_STATIC_PEERS=link.controller_ip)
        env_c = dict(network, ROS_STATIC_PEERS=link.plant_ip)
        plant = launcher.start('plant', link.argv(link.plant_ns, [
            install_exe('quad_plant', 'plant_node'), '--ros-args', '-p',
            f'publish_rate:={RATE}']), env_p)
        recorder = launcher.start('recorder', link.argv(link.plant_ns, [
            install_exe('quad_msgs_util', 'record'), '-o', str(bag), 'imu', 'motor_command',
            'rotor_speeds', '/diagnostics']), env_p)
        controller = launcher.start('controller', link.argv(link.controller_ns, [
            install_exe('quad_control', 'controller_node')]), env_c)
        plant.wait_for_line('first motor command at', START_TIMEOUT)
        for topic in ('/imu', '/motor_command', '/diagnostics'):
            recorder.wait_for_line(f'recording {topic} ', START_TIMEOUT)
        time.sleep(2.0)  # steady flight in the bag before the cut
        marks = plant.mark(), controller.mark()

        link.cut()
        cut = time.time()
        failsafe = plant.wait_for_line(r'no motor command for .*: failsafe hover', 10.0,
                                       start=marks[0])
        stale = controller.wait_for_line('no IMU for more than state_timeout', 10.0,
                                         start=marks[1])
        time.sleep(max(0.0, cut + CUT - time.time()))
        link.restore()
        up = time.time()
        released = plant.wait_for_line('motor commands are back: failsafe released', 30.0,
                                       start=marks[0])
        back = controller.wait_for_line('state is back: commanding again', 30.0,
                                        start=marks[1])
        time.sleep(3.0)  # steady flight in the bag after the recovery
        for process in (recorder, controller, plant):
            process.send_signal(signal.SIGINT)
            code = process.wait(30.0)
            assert code == 0 and 'Traceback' not in process.text(), process.describe()
    finally:
        launcher.stop_all()
        link.delete()

    timing = {'plant failsafe after the cut': log_time(failsafe) - cut,
              'controller stale after the cut': log_time(stale) - cut,
              'plant released after the link is up': log_time(released) - up,
              'controller commanding after the link is up': log_time(back) - up}
    print('network cut ' + ', '.join(f'{k}: {v:.3f} s' for k, v in timing.items()))
    assert 0.0 < timing['plant failsafe after the cut'] < 0.1 + 0.5
    assert 0.0 < timing['controller stale after the cut'] < 0.2 + 0.5

    series = read_bag_series(bag)
    commands = np.sort(series.get('motor_command').t_recv)
    gaps = np.diff(commands)
    worst = int(np.argmax(gaps))
    imu_gap = float(np.max(np.diff(series.get('imu').t)))
    print(f'bag: {series.message_count} messages; motor_command gap {gaps[worst]:.3f} s from '
          f'{commands[worst] - cut:+.3f} s after the cut; largest imu stamp gap {imu_gap:.3f} s')
    assert CUT - 0.5 < gaps[worst] < CUT + 5.0, gaps[worst]
    assert -0.5 < commands[worst] - cut < 0.5
    assert np.sort(gaps)[-2] < 0.5, 'a second interruption of the commands'
    assert imu_gap < 0.5, 'the plant stopped publishing'

    def levels(node: str) -> list[tuple[float, int, str]]:
        return [(d.t, s['level'], s['values'].get('failsafe', s['values'].get('stale', '')))
                for d in series.diagnostics for s in d.statuses
                if s['name'].split(':')[0] == node]
    plant_levels = levels('/plant')
    warn = [t for t, level, flag in plant_levels if level == 1 and flag == 'true'
            and cut <= t <= up + 1.0]
    assert warn, plant_levels
    assert any(level == 0 for t, level, _ in plant_levels if t < warn[0]), 'no OK before'
    assert any(level == 0 for t, level, _ in plant_levels if t > warn[-1]), 'no OK after'
    controller_levels = levels('/controller')
    stale_seen = [t for t, level, flag in controller_levels if level == 1 and flag == 'true'
                  and cut <= t <= up + 1.0]
    assert stale_seen, controller_levels
    assert any(level == 0 for t, level, _ in controller_levels if t > stale_seen[-1])
    print(f'diagnostics in the bag: plant WARN (failsafe) {warn[0] - cut:+.3f} s after the cut, '
          f'controller WARN (stale) {stale_seen[0] - cut:+.3f} s after the cut (delivered '
          'after the link was back)')
