"""
Shared pytest fixtures: ROS isolation, install-space paths and markers.

- At import (before any test module can import rclpy) DDS is confined to this host:
  discovery with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, the transports with our Fast DDS
  profile (shared memory + loopback UDP, tests/dds_profile.py; ``QUAD_DDS_CONFINE=0`` opts out,
  only for tests that need a network between namespaces), and the pytest process gets a
  ROS_DOMAIN_ID if it has none.
- ``ros_env`` gives each test a copy of os.environ with its own ROS_DOMAIN_ID (1..101, never
  the pytest process's own) and the colcon install space on the paths, for subprocesses.
- ``install_exe(pkg, exe)`` is the path of an installed executable, install/<pkg>/lib/<pkg>/<exe>.

Markers, set by folder (:data:`FOLDER_MARKERS`): ``integration``, ``reliability``, ``repository``.
Every test runs in CI; markers only select (``make test PYTEST_ARGS='-m "not reliability"'``).
"""

import importlib.util
import itertools
import os
import sys

import dds_profile
import pytest

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INSTALL_DIR = os.path.join(REPO_ROOT, 'install')
VENV_DIR = os.path.join(REPO_ROOT, '.venv')
PACKAGES = ('quad_plant', 'quad_control', 'quad_msgs_util')
PY_SITE = 'python%d.%d' % sys.version_info[:2]

# Fast DDS on Linux with the default port mapping supports domain ids 0..101; 0 is the shared
# default, so tests use 1..101.
DOMAIN_MIN = 1
DOMAIN_MAX = 101

# Session-level guard: set before anything in the test session initialises DDS.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
dds_profile.confine(os.environ)
if not os.environ.get('ROS_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_MIN + os.getpid() % (DOMAIN_MAX - DOMAIN_MIN + 1))

_SESSION_DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
_domain_counter = itertools.count()
_DOMAIN_BASE = os.getpid() * 7919


def _prepend(env, var, entries):
    """Put entries at the front of a path-like variable in env, without duplicates."""
    current = [p for p in env.get(var, '').split(os.pathsep) if p]
    new = [e for e in entries if e not in current]
    if new:
        env[var] = os.pathsep.join(new + current)


def _install_paths(env):
    """Make the install space (and the venv prefix) visible in env, as tools/env.sh does."""
    prefixes = [os.path.join(INSTALL_DIR, p) for p in PACKAGES]
    prefixes = [p for p in prefixes if os.path.isdir(p)]
    ament = prefixes + ([VENV_DIR] if os.path.isdir(VENV_DIR) else [])
    _prepend(env, 'AMENT_PREFIX_PATH', ament)
    python_dirs = []
    for p in PACKAGES:
        # --symlink-install puts the package (and its egg-info) under build/<pkg>
        for d in (os.path.join(REPO_ROOT, 'build', p),
                  os.path.join(INSTALL_DIR, p, 'lib', PY_SITE, 'site-packages')):
            if os.path.isdir(d):
                python_dirs.append(d)
    _prepend(env, 'PYTHONPATH', python_dirs)
    venv_bin = os.path.join(VENV_DIR, 'bin')
    if os.path.isdir(venv_bin):
        _prepend(env, 'PATH', [venv_bin])
    return env


# When pytest runs without `source tools/env.sh`, make the install space visible anyway: to
# subprocesses through os.environ, and to this process through sys.path.
_install_paths(os.environ)
for _pkg in PACKAGES:
    _spec = importlib.util.find_spec(_pkg)
    if _spec is None or _spec.origin is None:  # absent, or only the source folder (namespace)
        _built = os.path.join(REPO_ROOT, 'build', _pkg)
        sys.path.insert(0, _built if os.path.isdir(_built) else os.path.join(REPO_ROOT, _pkg))


def _next_domain_id():
    """
    Return a ROS_DOMAIN_ID in 1..101, a different one for each of 100 successive calls.

    The sequence starts at an offset derived from the pid, so concurrent pytest processes
    usually start apart, and it skips the pytest process's own domain. After 100 calls it
    wraps around; tests run one after another, so a reused id belongs to a finished test.
    """
    span = DOMAIN_MAX - DOMAIN_MIN + 1
    while True:
        candidate = DOMAIN_MIN + (_DOMAIN_BASE + next(_domain_counter)) % span
        if candidate != _SESSION_DOMAIN:
            return candidate


def install_exe(pkg, exe, must_exist=True):
    """Return the path of executable exe of package pkg in the colcon install space."""
    path = os.path.join(INSTALL_DIR, pkg, 'lib', pkg, exe)
    if must_exist and not os.path.exists(path):
        raise FileNotFoundError(
            '%s not found: run `make setup` (colcon build) first' % path)
    return path


#: The kind of test each folder of tests/ holds, set as a marker on every test in it (a
#: test file carries no kind marker of its own). Unit tests live in each package's test/.
FOLDER_MARKERS = {
    'integration': 'integration: nodes, CLIs and packages together (processes, DDS, in-process)',
    'reliability': 'reliability: faults, load, network cuts, hostile inputs and peers (DDS)',
    'repository': 'repository: the tree as a whole: lint, workspace, README and doc tables',
}


def pytest_configure(config):
    for line in FOLDER_MARKERS.values():
        config.addinivalue_line('markers', line)
    config.addinivalue_line('markers', 'linter: code style checks (ament linters)')


def pytest_collection_modifyitems(config, items):
    tests_dir = os.path.dirname(os.path.abspath(__file__))
    for item in items:
        relative = os.path.relpath(str(item.fspath), tests_dir).split(os.sep)
        if len(relative) > 1 and relative[0] in FOLDER_MARKERS:
            item.add_marker(relative[0])


@pytest.fixture(name='install_exe')
def install_exe_fixture():
    """Return the install_exe(pkg, exe) helper."""
    return install_exe


@pytest.fixture
def ros_domain_id():
    """Return a fresh ROS_DOMAIN_ID (int) for this test."""
    return _next_domain_id()


@pytest.fixture
def ros_env(ros_domain_id):
    """
    Return an environment dict for ROS subprocesses of this test.

    A copy of os.environ with the test's own ROS_DOMAIN_ID, LOCALHOST discovery, the Fast DDS
    profile that keeps the transports on this host (``dds_profile.unconfined(env)`` is the
    explicit opt-out) and the install space on AMENT_PREFIX_PATH / PYTHONPATH / PATH.
    In-process nodes join the same domain with
    ``rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))``.
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    dds_profile.confine(env)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('ROS_LOG_DIR', os.path.join(REPO_ROOT, 'log', 'ros'))
    env.setdefault('MPLBACKEND', 'Agg')
    env['PYTHONUNBUFFERED'] = '1'
    return _install_paths(env)


@pytest.fixture(scope='session')
def repo_root():
    """Return the repository root directory."""
    return REPO_ROOT
