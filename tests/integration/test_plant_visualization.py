"""
quad_plant.plant_visualization with real rclpy nodes: what reaches /tf, robot_description, pose.

tf2_msgs is not a PyPI wheel, so the transforms are checked through the very code path that
fills /tf (PlantVisualization.publish), handed to a recording stand-in of the /tf topics: frames,
stamps (the state's; the static one the first state's) and values against the plant's state.
With a real subscriber in the same process (a private Context on the test's domain):
robot_description is received late (transient local) and parses, pose and markers arrive with
the state's values. Where tf2_msgs is not importable the node says TF is off in one INFO line.
"""

from __future__ import annotations

from contextlib import contextmanager
import time
from typing import Any, Iterator
import xml.etree.ElementTree as ET

from node_harness import LogCapture
import pytest

NS = 1_000_000_000
VOLTS = (6.0, 6.3, 5.8, 6.1)


class RecordingTf:
    """Stands in for the /tf topics: keeps what would be published, as plain tuples."""

    def __init__(self) -> None:
        self.dynamic: list[list[tuple]] = []
        self.static: list[list[tuple]] = []

    @staticmethod
    def _plain(transforms: Any) -> list[tuple]:
        rows = []
        for t in transforms:
            stamp = t.header.stamp.sec * NS + t.header.stamp.nanosec
            tr, r = t.transform.translation, t.transform.rotation
            rows.append((stamp, t.header.frame_id, t.child_frame_id, (tr.x, tr.y, tr.z),
                         (r.x, r.y, r.z, r.w)))
        return rows

    def subscribers(self) -> int:
        return 1

    def send(self, transforms: Any) -> None:
        self.dynamic.append(self._plain(transforms))

    def send_static(self, transforms: Any) -> None:
        self.static.append(self._plain(transforms))


@contextmanager
def nodes(ros_domain_id: int, namespace: str) -> Iterator[tuple[Any, Any, Any]]:
    """Yield (plant-side node, listener node, executor) in a Context of this test only."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        source = rclpy.create_node('plant', namespace=namespace, context=context)
        listener = rclpy.create_node('listener', namespace=namespace, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(source)
        executor.add_node(listener)
        try:
            yield source, listener, executor
        finally:
            executor.shutdown()
            listener.destroy_node()
            source.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def spin_until(executor: Any, done: Any, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    return done()


def simulation(mode: str) -> Any:
    from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
    from quad_plant.simulation import Simulation
    vehicle = load_vehicle(default_vehicle_file())
    return vehicle, Simulation(vehicle, mode, initial_attitude=[0.2, -0.1, 0.5],
                               initial_position=[1.0, 2.0, 3.0])


def test_transforms_through_the_publish_path(ros_domain_id):
    from quad_plant.plant_visualization import PlantVisualization, VisualizationOptions
    from quad_plant.vehicle_frames import frame_prefix
    for mode in ('attitude', 'free_flight'):
        with nodes(ros_domain_id, '/v0') as (source, _listener, _executor):
            vehicle, sim = simulation(mode)
            recorder = RecordingTf()
            prefix = frame_prefix('auto', source.get_namespace())
            view = PlantVisualization(source, vehicle, mode, prefix, VisualizationOptions(),
                                      tf_output=recorder)
            states = []
            for step in range(3):
                sim.advance(VOLTS, 0.002)
                state = sim.snapshot()
                stamp = 5 * NS + state.time_ns  # a stamp other than the state's time
                view.publish(stamp, state)
                states.append((stamp, state))
            first_stamp = states[0][0]
            if mode == 'attitude':
                assert recorder.static == [[(first_stamp, 'v0/odom', 'v0/stand',
                                             (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))]]
            else:
                assert recorder.static == []
            assert len(recorder.dynamic) == 3
            for rows, (stamp, state) in zip(recorder.dynamic, states):
                assert [row[0] for row in rows] == [stamp] * 5
                assert [row[1:3] for row in rows] == [
                    ('v0/odom' if mode == 'free_flight' else 'v0/stand', 'v0/base_link')] + [
                    ('v0/base_link', f'v0/rotor_{i}') for i in range(1, 5)]
                body = rows[0]
                position = state.position if mode == 'free_flight' else (0.0, 0.0, 0.0)
                assert body[3] == position and body[4] == state.orientation
                arm = vehicle.arm_length
                assert [row[3] for row in rows[1:]] == [(arm, 0.0, 0.0), (0.0, -arm, 0.0),
                                                        (-arm, 0.0, 0.0), (0.0, arm, 0.0)]
            # The rotors turned between the first and the last state.
            assert recorder.dynamic[0][1][4] != recorder.dynamic[-1][1][4]
            # A state re-published with its stamp (lockstep watchdog): no second /tf message.
            view.publish(*states[-1])
            assert len(recorder.dynamic) == 3 and len(recorder.static) <= 1


def test_topics_reach_a_subscriber(ros_domain_id):
    from geometry_msgs.msg import PoseStamped, Vector3, Vector3Stamped
    from quad_msgs_util.attitude_math import rotation_matrix
    from quad_plant.plant_visualization import (LATCHED_QOS, PlantVisualization,
                                                tf_message_type, VisualizationOptions)
    from quad_plant.vehicle_frames import frame_prefix
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    with nodes(ros_domain_id, '/v3') as (source, listener, executor):
        vehicle, sim = simulation('attitude')
        log = LogCapture()
        source.get_logger = lambda: log
        clock = [0.0]
        view = PlantVisualization(source, vehicle, 'attitude',
                                  frame_prefix('auto', source.get_namespace()),
                                  VisualizationOptions(marker_rate=10.0),
                                  monotonic=lambda: clock[0])
        message_type, reason = tf_message_type()
        if message_type is None:
            assert view.tf_output is None
            (line,) = log.find('TF off', 'info')
            assert reason in line and 'tf2_msgs' in line
        else:
            assert view.tf_output is not None and not log.find('TF off')
        got: dict[str, list] = {'description': [], 'pose': [], 'joints': [], 'markers': []}
        # Subscribed after it was published: transient local hands it over all the same.
        listener.create_subscription(String, 'robot_description', got['description'].append,
                                     LATCHED_QOS)
        reliable = QoSProfile(depth=10)
        listener.create_subscription(PoseStamped, 'pose', got['pose'].append, reliable)
        listener.create_subscription(JointState, 'joint_states', got['joints'].append,
                                     reliable)
        markers_sub = listener.create_subscription(MarkerArray, 'markers', got['markers'].append,
                                                   reliable)
        publishers = (view.pose_pub, view.joint_pub, view.marker_pub)
        assert spin_until(executor, lambda: got['description'] and all(
            p.get_subscription_count() for p in publishers))
        root = ET.fromstring(got['description'][0].data)
        assert [link.get('name') for link in root.findall('link')][0] == 'v3/base_link'
        sim.advance(VOLTS, 0.01)
        state = sim.snapshot()
        view.publish(state.time_ns, state)
        assert spin_until(executor, lambda: got['pose'] and got['joints'] and got['markers'])
        pose = got['pose'][0]
        assert pose.header.frame_id == 'v3/odom'
        assert pose.header.stamp.sec * NS + pose.header.stamp.nanosec == state.time_ns
        o = pose.pose.orientation
        assert (o.x, o.y, o.z, o.w) == state.orientation
        joints = got['joints'][0]
        assert list(joints.name) == [f'v3/rotor_{i}_joint' for i in range(1, 5)]
        assert tuple(joints.velocity) == state.rotor_speeds
        assert list(joints.position) == view.rotor_angles.angles
        arrows = got['markers'][0].markers
        assert [m.id for m in arrows] == [0, 1, 2, 3]
        assert {m.header.frame_id for m in arrows} == {'v3/odom'}
        lengths = [m.points[1].z - m.points[0].z for m in arrows]
        assert all(length > 0.0 for length in lengths)

        # Markers watched: the plant follows attitude_reference and draws it as a ghost frame.
        assert view.reference_sub is not None
        reference = listener.create_publisher(Vector3Stamped, 'attitude_reference', reliable)
        assert spin_until(executor, lambda: view.reference_sub.get_publisher_count())
        reference.publish(Vector3Stamped(vector=Vector3(x=0.1, y=-0.2, z=0.3)))
        assert spin_until(executor, lambda: view.reference is not None)
        got['markers'].clear()
        view.publish(state.time_ns + 1, state)  # within the marker period: none
        clock[0] += 0.1
        view.publish(state.time_ns + 2, state)
        assert spin_until(executor, lambda: got['markers'])
        (array,) = got['markers']
        ghost = [m for m in array.markers if m.ns == 'reference']
        rows = rotation_matrix(0.1, -0.2, 0.3)
        length = 1.5 * vehicle.arm_length
        for axis, marker in enumerate(ghost):
            tail, head = marker.points
            assert (tail.x, tail.y, tail.z) == (0.0, 0.0, 0.0)
            assert [head.x, head.y, head.z] == pytest.approx([length * r[axis] for r in rows])
        assert len(ghost) == 3
        # Nobody watches any more: the plant stops following the reference.
        listener.destroy_subscription(markers_sub)
        assert spin_until(executor, lambda: not view.marker_pub.get_subscription_count())
        clock[0] += 0.1
        view.publish(state.time_ns + 3, state)
        assert view.reference_sub is None and view.reference is None


def test_options_turn_tf_and_markers_off(ros_domain_id):
    from quad_plant.plant_visualization import PlantVisualization, VisualizationOptions
    with nodes(ros_domain_id, '/') as (source, _listener, _executor):
        vehicle, sim = simulation('free_flight')
        log = LogCapture()
        source.get_logger = lambda: log
        view = PlantVisualization(source, vehicle, 'free_flight', '', VisualizationOptions(
            publish_tf=False, publish_markers=False))
        assert view.tf_output is None and view.marker_pub is None
        assert log.find('TF off: parameter publish_tf is false', 'info')
        assert view.frames.body == 'base_link' and view.frames.world == 'odom'
        state = sim.snapshot()
        view.publish(state.time_ns, state)  # nothing subscribed, nothing to fail
        assert view.rotor_angles.angles == [0.0] * 4


def test_rviz_config_shows_these_topics():
    """The installed RViz config names the topics and the world frame published here."""
    import yaml
    from ament_index_python.packages import get_package_share_directory
    from quad_plant.plant_visualization import MARKERS, POSE, ROBOT_DESCRIPTION
    from quad_plant.plant_visualization import VisualizationOptions
    path = f'{get_package_share_directory("quad_plant")}/rviz/quad.rviz'
    with open(path, encoding='utf-8') as stream:
        config = yaml.safe_load(stream)
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == VisualizationOptions().world_frame
    displays = {d['Class'].split('/')[-1]: d for d in manager['Displays']}
    assert {'TF', 'RobotModel', 'MarkerArray', 'Pose'} <= set(displays)
    model = displays['RobotModel']
    assert model['Description Source'] == 'Topic'
    assert model['Description Topic']['Value'] == '/' + ROBOT_DESCRIPTION
    assert model['Description Topic']['Durability Policy'] == 'Transient Local'
    assert displays['MarkerArray']['Topic']['Value'] == '/' + MARKERS
    assert displays['Pose']['Topic']['Value'] == '/' + POSE


def test_tf_topics_names_and_qos():
    """The real /tf output (used only with tf2_msgs): topic names, QoS, one message a call."""
    from quad_plant.plant_visualization import LATCHED_QOS, TF_QOS, TfTopics
    from rclpy.qos import DurabilityPolicy

    class Message:
        def __init__(self, transforms):
            self.transforms = transforms

    class Publisher:
        def __init__(self, topic, qos):
            self.topic, self.qos, self.sent = topic, qos, []

        def publish(self, message):
            self.sent.append(message)

        def get_subscription_count(self):
            return 2

    class Node:
        def __init__(self):
            self.publishers = {}

        def create_publisher(self, msg_type, topic, qos):
            assert msg_type is Message
            self.publishers[topic] = Publisher(topic, qos)
            return self.publishers[topic]

    node = Node()
    topics = TfTopics(node, Message)
    assert set(node.publishers) == {'/tf', '/tf_static'}
    assert node.publishers['/tf'].qos == TF_QOS and TF_QOS.depth == 100
    assert node.publishers['/tf_static'].qos == LATCHED_QOS
    assert LATCHED_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert topics.subscribers() == 2
    topics.send(('a', 'b'))
    topics.send_static(('c',))
    assert [m.transforms for m in node.publishers['/tf'].sent] == [['a', 'b']]
    assert [m.transforms for m in node.publishers['/tf_static'].sent] == [['c']]
