"""
The Fast DDS profile that keeps our participants on this host, for tests and benchmarks.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` only limits where discovery is sent; Fast DDS
still listens on every interface, so a participant elsewhere that names this host in
``ROS_STATIC_PEERS`` reaches our nodes. ``quad_msgs_util/config/fastdds_localhost.xml``
restricts the transports to shared memory and loopback UDP. Fast DDS 2.x (Jazzy, the PyPI
wheels) reads it from ``FASTRTPS_DEFAULT_PROFILES_FILE``, 3.x from
``FASTDDS_DEFAULT_PROFILES_FILE``: both are set.

:func:`confine` is what ``tools/env.sh`` does, for an environment dict: tests/conftest.py
applies it to ``os.environ`` at import (every test and child process inherits it),
tests/benchmarks/benchlib.py to each benchmark process. ``QUAD_DDS_CONFINE=0`` is the one
explicit opt-out (:func:`unconfined`), for the tests that need a real network between
namespaces and for measuring the profile's cost.
"""

from __future__ import annotations

import os
from typing import MutableMapping

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROFILE_NAME = 'fastdds_localhost.xml'
SOURCE_PROFILE = os.path.join(REPO_ROOT, 'quad_msgs_util', 'config', PROFILE_NAME)
INSTALLED_PROFILE = os.path.join(REPO_ROOT, 'install', 'quad_msgs_util', 'share',
                                 'quad_msgs_util', 'config', PROFILE_NAME)
PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
OPT_OUT_VAR = 'QUAD_DDS_CONFINE'


def profile_path() -> str:
    """Return the installed profile when the install space has it, else the source file."""
    return INSTALLED_PROFILE if os.path.isfile(INSTALLED_PROFILE) else SOURCE_PROFILE


def opted_out(env: MutableMapping[str, str]) -> bool:
    """Return True when ``env`` explicitly asks for unconfined DDS (QUAD_DDS_CONFINE=0)."""
    return env.get(OPT_OUT_VAR) == '0'


def confine(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """
    Point ``env``'s Fast DDS profile variables at our profile (in place; returns ``env``).

    With QUAD_DDS_CONFINE=0 the variables are removed instead, as tools/env.sh does.
    """
    if opted_out(env):
        for var in PROFILE_VARS:
            env.pop(var, None)
    else:
        for var in PROFILE_VARS:
            env[var] = profile_path()
    return env


def is_confined(env: MutableMapping[str, str]) -> bool:
    """Return True when ``env`` selects our profile for Fast DDS 2.x (the one we run)."""
    return os.path.basename(env.get(PROFILE_VARS[0], '')) == PROFILE_NAME


def unconfined(env: MutableMapping[str, str]) -> dict[str, str]:
    """Return a copy of ``env`` without the profile, with the explicit opt-out set."""
    out = dict(env)
    out[OPT_OUT_VAR] = '0'
    return dict(confine(out))
