"""
The real /tf and /tf_static, with tf2_msgs built here by tools/build_tf2_msgs.py.

tf2_msgs is not a PyPI wheel; the script builds its TFMessage from the venv's rosidl generators
into a scratch prefix (about 3 s), and a child process with that prefix on its paths runs the
plant's PlantVisualization with the real TfTopics and a listener. Checked: the generated type
has Jazzy's type hash (so real tf2 nodes match it), /tf carries the state's transforms with its
stamps, a late /tf_static subscriber still gets the stand (transient local).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: RIHS01 type hash of tf2_msgs/msg/TFMessage in ROS 2 Jazzy.
JAZZY_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
NS = 1_000_000_000

CHILD = r"""
import json, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from tf2_msgs.msg import TFMessage
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.plant_visualization import (LATCHED_QOS, TF_QOS, PlantVisualization, TfTopics,
                                            VisualizationOptions)
from quad_plant.simulation import Simulation
from quad_plant.vehicle_frames import frame_prefix

def rows(message):
    out = []
    for t in message.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append([t.header.stamp.sec * 10**9 + t.header.stamp.nanosec, t.header.frame_id,
                    t.child_frame_id, [tr.x, tr.y, tr.z], [r.x, r.y, r.z, r.w]])
    return out

rclpy.init()
plant = rclpy.create_node('plant', namespace='/v0')
listener = rclpy.create_node('listener')
executor = SingleThreadedExecutor()
executor.add_node(plant)
executor.add_node(listener)
vehicle = load_vehicle(default_vehicle_file())
sim = Simulation(vehicle, 'attitude', initial_attitude=[0.2, -0.1, 0.5])
view = PlantVisualization(plant, vehicle, 'attitude', frame_prefix('auto', plant.get_namespace()),
                          VisualizationOptions())
dynamic, static = [], []
listener.create_subscription(TFMessage, '/tf', dynamic.append, TF_QOS)
end = time.monotonic() + 10
while not view.tf_output.subscribers() and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.02)
states = []
for _ in range(3):
    sim.advance((6.0, 6.3, 5.8, 6.1), 0.002)
    state = sim.snapshot()
    view.publish(state.time_ns, state)
    states.append([state.time_ns, list(state.orientation)])
listener.create_subscription(TFMessage, '/tf_static', static.append, LATCHED_QOS)
while (len(dynamic) < 3 or not static) and time.monotonic() < end:
    executor.spin_once(timeout_sec=0.02)
json.dump({'output': type(view.tf_output).__name__, 'states': states,
           'dynamic': [rows(m) for m in dynamic], 'static': [rows(m) for m in static]},
          sys.stdout)
"""


@pytest.fixture(scope='module')
def tf2_prefix(tmp_path_factory) -> Path:
    """Build tf2_msgs/msg/TFMessage into a scratch prefix (never into the venv)."""
    prefix = tmp_path_factory.mktemp('tf2_msgs_prefix')
    result = subprocess.run([sys.executable, str(ROOT / 'tools' / 'build_tf2_msgs.py'),
                             str(prefix)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    return prefix


def test_generated_type_is_jazzys(tf2_prefix):
    description = json.loads(
        (tf2_prefix / 'share' / 'tf2_msgs' / 'msg' / 'TFMessage.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == JAZZY_HASH


def test_real_tf_reaches_a_listener(tf2_prefix, ros_env):
    site = next(tf2_prefix.glob('lib/python3*/site-packages'))
    env = dict(ros_env)
    env['PYTHONPATH'] = os.pathsep.join([str(site), env.get('PYTHONPATH', '')])
    env['LD_LIBRARY_PATH'] = os.pathsep.join([str(tf2_prefix / 'lib'),
                                              env.get('LD_LIBRARY_PATH', '')])
    result = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                            env=env, timeout=60)
    assert result.returncode == 0, result.stderr[-2000:]
    got = json.loads(result.stdout)
    assert got['output'] == 'TfTopics'  # the real topics, not the stand-in
    assert len(got['dynamic']) == 3
    for message, (stamp, orientation) in zip(got['dynamic'], got['states']):
        body = message[0]
        assert body == [stamp, 'v0/stand', 'v0/base_link', [0.0, 0.0, 0.0], orientation]
        assert [row[2] for row in message[1:]] == [f'v0/rotor_{i}' for i in range(1, 5)]
        assert {row[0] for row in message} == {stamp}
    first_stamp = got['states'][0][0]
    assert got['static'] == [[[first_stamp, 'v0/odom', 'v0/stand', [0.0, 0.0, 0.0],
                               [0.0, 0.0, 0.0, 1.0]]]]
