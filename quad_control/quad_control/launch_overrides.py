"""
The parameters file attitude_sim.launch.py gives a composed ``attitude_sim`` (no launch import).

``-p plant:name:=value`` reaches only a node outside any namespace, so the launch puts the
per-node overrides in a parameters file keyed ``/**/plant`` and ``/**/controller``, which
match in every namespace. The file is written into the launch's own log directory under a
name fixed by the namespace: it stays with that launch's logs, and a launch no longer leaves
a temporary ``attitude_sim_*.yaml`` behind in /tmp.
"""

from __future__ import annotations

import os
import re

import yaml


def attitude_sim_overrides(time_mode: str, controller: str, use_sim_time: bool) -> dict:
    """Return the parameters file content for the composed plant and controller."""
    return {
        '/**/plant': {'ros__parameters': {'time_mode': time_mode}},
        '/**/controller': {'ros__parameters': {'controller': controller,
                                               'use_sim_time': use_sim_time}},
    }


def overrides_path(directory: str, namespace: str) -> str:
    """Return the file of one namespace's overrides in ``directory`` (one per vehicle)."""
    tag = re.sub(r'[^A-Za-z0-9_]+', '_', namespace).strip('_')
    return os.path.join(directory, f'attitude_sim{"_" + tag if tag else ""}_overrides.yaml')


def write_overrides(directory: str, namespace: str, overrides: dict) -> str:
    """Write ``overrides`` to :func:`overrides_path` (replacing it); return the path."""
    os.makedirs(directory, exist_ok=True)
    path = overrides_path(directory, namespace)
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(overrides, stream)
    return path
