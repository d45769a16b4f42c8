"""
DDS stays on this host: a participant in another network namespace cannot reach our nodes.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone limits only where discovery is sent; Fast
DDS listens on 0.0.0.0, so a participant that names this host in ``ROS_STATIC_PEERS`` discovers
our nodes and can command them. Our Fast DDS profile (quad_msgs_util/config/
fastdds_localhost.xml, selected by tools/env.sh and the tests' environment) keeps the
transports to shared memory and loopback UDP.

The experiment builds two network namespaces joined by a veth pair (10.201.x.1/30 and .2/30,
inside the namespaces only; the host's interfaces are not touched)::

    [ns "ours": controller_node]  veth -- veth  [ns "outside": tests/dds_peer.py, own /dev/shm]

The outside peer has ROS_STATIC_PEERS = our veth address and its own /dev/shm (a private
mount namespace with a fresh tmpfs: shared memory ignores network namespaces, and a peer on
another machine has no access to ours). It offers a setpoint publisher like ``ros2 topic pub``
and sends roll 20 deg as soon as it matches a subscriber.

- without the profile (``dds_profile.unconfined``: the state before this fix) the peer sees
  ``/controller``, matches its setpoint subscription, receives its /diagnostics, and the
  controller accepts the foreign setpoint;
- with the profile (the tests' default environment) the peer sees no node and no topic and
  matches nothing for 8 s, while a peer inside our namespace, on the same profile, sees the
  controller at once (the controller was up and reachable on this host all along).

Needs root, iproute2 and util-linux ``unshare``; skipped otherwise. Namespaces are deleted in
``finally``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
from typing import Any
import xml.etree.ElementTree as ElementTree

import dds_profile
import pytest
import ros_processes
from veth_namespaces import VethNamespaces

launcher = ros_processes.launcher  # fixture

PEER = str(Path(__file__).resolve().parents[1] / 'dds_peer.py')  # tests/dds_peer.py
WATCH = 8.0  # s the outside peer watches a confined controller
START_TIMEOUT = 60.0
XMLNS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


class TwoNamespaces(VethNamespaces):
    """Network namespaces "ours" and "outside" joined by a veth pair."""

    def __init__(self) -> None:
        super().__init__(('qdc{tag}o', 'qdc{tag}x'), ('qdc{tag}a', 'qdc{tag}b'), '10.201.0')
        self.ours, self.outside = self.namespaces
        self.ours_if, self.outside_if = self.interfaces
        self.ours_ip, self.outside_ip = self.addresses

    def in_ours(self, argv: list[str]) -> list[str]:
        return ['ip', 'netns', 'exec', self.ours, *argv]

    def in_outside(self, argv: list[str]) -> list[str]:
        """Run argv in the outside namespace with a /dev/shm of its own (a fresh tmpfs)."""
        return ['ip', 'netns', 'exec', self.outside, 'unshare', '--mount',
                '--propagation', 'private', 'sh', '-c',
                'mount -t tmpfs quad_peer_shm /dev/shm && exec "$0" "$@"', *argv]


def _summary(process: Any) -> dict[str, Any]:
    """Wait for the peer to exit; return its JSON summary (its last output line)."""
    code = process.wait(60.0)
    lines = [line for line in process.stdout.splitlines() if line.startswith('{')]
    assert code == 0 and lines, process.describe()
    return json.loads(lines[-1])


def test_profile_allows_only_shared_memory_and_loopback() -> None:
    root = ElementTree.parse(dds_profile.SOURCE_PROFILE).getroot()
    transports = {d.findtext(f'{XMLNS}transport_id'): d
                  for d in root.iter(f'{XMLNS}transport_descriptor')}
    participant = root.find(f'{XMLNS}profiles/{XMLNS}participant')
    assert participant is not None and participant.get('is_default_profile') == 'true'
    rtps = participant.find(f'{XMLNS}rtps')
    assert rtps.findtext(f'{XMLNS}useBuiltinTransports') == 'false'
    used = [t.text for t in rtps.iter(f'{XMLNS}transport_id')]
    kinds = sorted(transports[t].findtext(f'{XMLNS}type') for t in used)
    assert kinds == ['SHM', 'UDPv4'], kinds
    udp = next(transports[t] for t in used if transports[t].findtext(f'{XMLNS}type') == 'UDPv4')
    assert [a.text for a in udp.iter(f'{XMLNS}address')] == ['127.0.0.1']


def test_tests_and_env_sh_select_the_installed_profile(
        ros_env: dict[str, str], repo_root: str) -> None:
    assert dds_profile.is_confined(ros_env) and dds_profile.is_confined(os.environ)
    assert os.path.isfile(dds_profile.INSTALLED_PROFILE), 'rebuild: the profile is not installed'
    script = ('source tools/env.sh && echo "$FASTRTPS_DEFAULT_PROFILES_FILE" '
              '"$FASTDDS_DEFAULT_PROFILES_FILE" "${QUAD_DDS_CONFINE:-}"')
    fresh = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/root')}
    shown = subprocess.run(['bash', '--noprofile', '--norc', '-c', script], cwd=repo_root,
                           env=fresh, capture_output=True, text=True, timeout=60)
    assert shown.stdout.split() == [dds_profile.INSTALLED_PROFILE] * 2, shown
    opted = subprocess.run(['bash', '--noprofile', '--norc', '-c', script], cwd=repo_root,
                           env=dict(fresh, QUAD_DDS_CONFINE='0',
                                    FASTRTPS_DEFAULT_PROFILES_FILE='/elsewhere.xml'),
                           capture_output=True, text=True, timeout=60)
    assert opted.stdout.split() == ['0'], opted


@pytest.mark.integration
def test_a_peer_in_another_namespace_matches_nothing_with_the_profile(
        launcher: Any, ros_env: dict[str, str], install_exe: Any) -> None:
    if os.geteuid() != 0 or not (shutil.which('ip') and shutil.which('unshare')):
        pytest.skip('needs root, iproute2 (ip netns, veth) and unshare')
    assert dds_profile.is_confined(ros_env)
    unconfined = dds_profile.unconfined(ros_env)
    net = TwoNamespaces()
    try:
        net.create()
        attacker_env = dict(unconfined, ROS_STATIC_PEERS=net.ours_ip)  # Fast DDS defaults
        controller_argv = net.in_ours([install_exe('quad_control', 'controller_node')])

        # Before the fix: LOCALHOST discovery only. The foreign peer gets in.
        controller = launcher.start('controller (no profile)', controller_argv, unconfined)
        controller.wait_for_line(r'controller \w+, vehicle', START_TIMEOUT)
        attacker = launcher.start('outside peer', net.in_outside(
            [sys.executable, PEER, '--seconds', '30', '--until-matched']), attacker_env)
        seen = _summary(attacker)
        print(f'without the profile the outside peer saw: {seen}')
        assert '/controller' in seen['nodes'], (seen, attacker.describe())
        assert seen['setpoint_subscribers'] >= 1 and seen['diagnostics_received'] >= 1, seen
        assert '/motor_command' in seen['topics'], seen
        controller.wait_for_line('setpoint accepted: roll 0.35', 10.0,
                                 hint='the foreign setpoint should have been accepted')
        controller.stop()

        # With the profile (the default environment): nothing gets in.
        controller = launcher.start('controller (profile)', controller_argv, ros_env)
        controller.wait_for_line(r'controller \w+, vehicle', START_TIMEOUT)
        attacker = launcher.start('outside peer', net.in_outside(
            [sys.executable, PEER, '--seconds', str(WATCH)]), attacker_env)
        local = launcher.start('peer in our namespace', net.in_ours(
            [sys.executable, PEER, '--seconds', '30', '--until-matched']), ros_env)
        here = _summary(local)
        outside = _summary(attacker)
        print(f'with the profile the outside peer saw: {outside}; a peer on this host saw '
              f'{here}')
        assert '/controller' in here['nodes'] and here['setpoint_subscribers'] >= 1, here
        assert outside == {'nodes': [], 'topics': [], 'setpoint_subscribers': 0,
                           'diagnostics_received': 0, 'matched_at': None}, outside
    finally:
        launcher.stop_all()
        net.delete()
