"""
Two network namespaces joined by a veth pair, for the DDS tests that need a real network.

Shared by tests/reliability/test_dds_confinement.py (is a peer outside the profile matched?) and
tests/reliability/test_reliability_netcut.py (cut the link, see the failsafes). Needs root and
iproute2;
names carry the test process's pid, so that parallel runs do not collide, and the /30 subnet
lives inside the namespaces only.
"""

from __future__ import annotations

import os
import subprocess


def ip(*args: str) -> None:
    """Run ``ip args``; a failure raises (with its output)."""
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True, timeout=30)


class VethNamespaces:
    """
    Namespaces ``namespaces`` joined by the veth pair ``interfaces``, one end in each.

    ``names`` and ``links`` are templates with ``{tag}`` (the pid); the ends get
    ``{network}.<subnet + 1>`` and ``.<subnet + 2>`` in a /30 chosen by the pid.
    """

    def __init__(self, names: tuple[str, str], links: tuple[str, str], network: str) -> None:
        tag = f'{os.getpid() % 100000}'
        self.namespaces = tuple(name.format(tag=tag) for name in names)
        self.interfaces = tuple(link.format(tag=tag) for link in links)
        subnet = os.getpid() % 64 * 4  # <network>.<subnet>/30, inside the namespaces only
        self.addresses = (f'{network}.{subnet + 1}', f'{network}.{subnet + 2}')
        self.created: list[str] = []

    def create(self) -> None:
        """Create both namespaces and the pair; address the ends, bring them and lo up."""
        for ns in self.namespaces:
            ip('netns', 'add', ns)
            self.created.append(ns)
        ip('link', 'add', self.interfaces[0], 'type', 'veth', 'peer', 'name',
           self.interfaces[1])
        for ns, interface, address in zip(self.namespaces, self.interfaces, self.addresses):
            ip('link', 'set', interface, 'netns', ns)
            ip('-n', ns, 'addr', 'add', f'{address}/30', 'dev', interface)
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            ip('-n', ns, 'link', 'set', interface, 'up')

    def delete(self) -> None:
        """Delete the namespaces (the veth pair goes with them)."""
        for ns in self.created:
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True, timeout=30)
        self.created = []
