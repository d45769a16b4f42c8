"""Workspace scaffold: colcon package types, install layout, ament index, DDS isolation."""

import glob
import json
import os
import subprocess
import sys

import conftest
from conftest import install_exe, PACKAGES, REPO_ROOT
import pytest

EXECUTABLES = {
    'quad_plant': ['plant_node'],
    'quad_control': ['controller_node', 'attitude_sim', 'setpoint', 'trajectory',
                     'run_scenario'],
    'quad_msgs_util': ['record', 'analyze'],
}


def test_domain_ids_are_distinct_and_in_range():
    ids = [conftest._next_domain_id() for _ in range(100)]
    assert len(set(ids)) == 100
    assert all(1 <= i <= 101 for i in ids)
    assert int(os.environ['ROS_DOMAIN_ID']) not in ids


def test_ros_env_isolates(ros_env):
    assert ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert ros_env['ROS_DOMAIN_ID'] != os.environ['ROS_DOMAIN_ID']
    assert 1 <= int(ros_env['ROS_DOMAIN_ID']) <= 101
    assert os.path.join(REPO_ROOT, 'install', 'quad_plant') in \
        ros_env['AMENT_PREFIX_PATH'].split(os.pathsep)


@pytest.mark.integration
def test_colcon_identifies_ament_python_packages():
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    out = subprocess.run(
        [colcon, 'list', '--base-paths'] + list(PACKAGES), cwd=REPO_ROOT,
        capture_output=True, text=True, check=True, timeout=60).stdout
    types = {line.split()[0]: line.split()[-1] for line in out.splitlines() if line}
    assert types == dict.fromkeys(PACKAGES, '(ros.ament_python)')


@pytest.mark.integration
@pytest.mark.parametrize('pkg', PACKAGES)
def test_executables_installed(pkg):
    for exe in EXECUTABLES[pkg]:
        assert os.access(install_exe(pkg, exe), os.X_OK)


@pytest.mark.integration
def test_share_files_installed(ros_env):
    script = (
        'import json, sys\n'
        'from ament_index_python.packages import get_package_share_directory as g\n'
        'print(json.dumps({p: g(p) for p in sys.argv[1:]}))\n')
    out = subprocess.run(
        [sys.executable, '-c', script] + list(PACKAGES), env=ros_env,
        capture_output=True, text=True, check=True, timeout=60).stdout
    shares = json.loads(out)
    for pkg in PACKAGES:
        share = shares[pkg]
        assert os.path.isfile(os.path.join(share, 'package.xml'))
        src = os.path.join(REPO_ROOT, pkg)
        for pattern in ('config/**/*.yaml', 'launch/**/*.py'):
            for path in glob.glob(os.path.join(src, pattern), recursive=True):
                rel = os.path.relpath(path, src)
                assert os.path.isfile(os.path.join(share, rel)), (
                    '%s not installed: run `make setup` to rebuild' % rel)


_SUB = """
import sys
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('scaffold_sub')
got = []
node.create_subscription(String, 'scaffold_probe', lambda m: got.append(m.data), 10)
end = node.get_clock().now().nanoseconds + int(float(sys.argv[1]) * 1e9)
while not got and node.get_clock().now().nanoseconds < end:
    rclpy.spin_once(node, timeout_sec=0.1)
print(got[0] if got else 'NOTHING', flush=True)
"""

_PUB = """
import time
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('scaffold_pub')
pub = node.create_publisher(String, 'scaffold_probe', 10)
for _ in range(200):
    pub.publish(String(data='hello'))
    time.sleep(0.05)
"""


@pytest.mark.integration
def test_dds_pubsub_within_domain_only(ros_env, ros_domain_id):
    other_env = dict(ros_env)
    other_env['ROS_DOMAIN_ID'] = str(conftest._next_domain_id())
    same = subprocess.Popen([sys.executable, '-c', _SUB, '8'], env=ros_env,
                            stdout=subprocess.PIPE, text=True)
    other = subprocess.Popen([sys.executable, '-c', _SUB, '4'], env=other_env,
                             stdout=subprocess.PIPE, text=True)
    pub = subprocess.Popen([sys.executable, '-c', _PUB], env=ros_env)
    try:
        assert same.communicate(timeout=30)[0].strip() == 'hello'
        assert other.communicate(timeout=30)[0].strip() == 'NOTHING'
    finally:
        for proc in (pub, same, other):
            proc.kill()
            proc.wait()
