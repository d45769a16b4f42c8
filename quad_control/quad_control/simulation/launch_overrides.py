"""
The parameters file attitude_sim.launch.py gives a composed ``attitude_sim`` (no launch import).

``-p plant:name:=value`` reaches only a node outside any namespace, so the launch puts the
per-node overrides in a parameters file keyed ``/**/plant`` and ``/**/controller``, which
match in every namespace. The file is written into the launch's own log directory under a
name fixed by the namespace: it stays with that launch's logs, and a launch no longer leaves
a temporary ``attitude_sim_*.yaml`` behind in /tmp.

Precedence (later wins), as nav2's bringup gives it: the package config files, or the
``params_file`` argument instead of them; then this launch's own arguments; then what an
including launch set with ``SetParameter`` / ``SetParametersFromFile``. launch_ros (jazzy,
``Node._perform_substitutions``) passes those global parameters FIRST (``-p`` / ``--params-file``
before the node's own parameters), so a package file keyed ``/**`` used to override them:
:func:`includer_parameters` re-applies them after the node's own parameters.
"""

from __future__ import annotations

import os
import re

from typing import Any, Sequence, Union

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


def parameter_files(params_file: str, defaults: Sequence[Any]) -> list:
    """Return the files a node starts from: ``params_file`` if given, else the package's."""
    return [params_file] if params_file.strip() else list(defaults)


def includer_parameters(global_params: Sequence[Union[tuple, str]]) -> list:
    """
    Return the including launch's global parameters as Node ``parameters`` entries, in order.

    ``global_params`` is launch_ros's ``context.launch_configurations['global_params']``:
    ``(name, value)`` pairs (SetParameter, values already evaluated and typed) and file paths
    (SetParametersFromFile). Consecutive pairs become one dict (a later pair wins); a file
    stays a file at its place, so the includer's own order is kept.
    """
    entries: list = []
    for item in global_params:
        if isinstance(item, tuple):
            name, value = item
            if not entries or not isinstance(entries[-1], dict):
                entries.append({})
            entries[-1][name] = list(value) if isinstance(value, tuple) else value
        else:
            entries.append(str(item))
    return entries
