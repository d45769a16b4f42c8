"""
example_position_controller as an adapter of its pure core: in-process, one test per path.

The node is built in a private rclpy Context on the test's ROS_DOMAIN_ID and never spun: the
odom callback, the diagnostics timer and ``set_parameters`` are called directly and what each
publisher is given is captured (tests/node_harness.py). The law and the sequencer themselves
are unit-tested in quad_control/test/test_position_law.py; here each test shows the node uses
them: what it sends for an odom (stamps, frames, the outer-loop rate), an arrival reported on
all three channels, bad odom refused and counted, the time base going back, and run-time
parameters refused with a reason (the old value kept) or applied. The DDS run is
tests/integration/test_position_example.py.
"""

from __future__ import annotations

from contextlib import contextmanager
import math
from typing import Any, Iterator

from node_harness import built_node
import pytest

NS = 1_000_000_000
STEP_NS = 4_000_000  # a 250 Hz plant's odom
WEIGHT = 0.65 * 9.81  # os4


@contextmanager
def example_node(domain_id: int, **parameters: Any) -> Iterator[Any]:
    """Yield the example node (private context), its publishes captured, its log kept."""
    from quad_control.examples.position_controller_node import (make_position_controller,
                                                                PositionControllerNode)
    with built_node(PositionControllerNode, make_position_controller, domain_id,
                    parameters) as (node, log):
        node.log = log
        yield node


def odometry(stamp_ns: int, position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 0.0, 1.0),
             velocity=(0.0, 0.0, 0.0)) -> Any:
    """Return an Odometry as the free-flight plant sends it (frames odom -> base_link)."""
    from nav_msgs.msg import Odometry
    from quad_msgs_util.ros.conversions import time_from_nanoseconds
    message = Odometry()
    message.header.stamp = time_from_nanoseconds(stamp_ns)
    message.header.frame_id = 'odom'
    message.child_frame_id = 'base_link'
    p, o, v = message.pose.pose.position, message.pose.pose.orientation, message.twist.twist.linear
    p.x, p.y, p.z = position
    o.x, o.y, o.z, o.w = orientation
    v.x, v.y, v.z = velocity
    return message


def sent(node: Any, topic: str) -> list:
    """Return the messages published on ``topic`` (relative name) so far."""
    return [message for name, message in node.published if name == '/' + topic]


def diagnostics(node: Any) -> dict[str, str]:
    """Return the values of the example's latest /diagnostics report."""
    node._publish_diagnostics()
    status = sent(node, 'diagnostics')[-1].status[0]
    return {'level': status.level, 'message': status.message,
            **{value.key: value.value for value in status.values}}


def test_an_odom_is_answered_with_attitude_and_thrust_at_the_outer_loop_rate(ros_domain_id):
    with example_node(ros_domain_id, waypoints=[0.0, 0.0, 1.0, 0.0]) as node:
        for k in range(10):  # 40 ms of 250 Hz odom at the origin, the waypoint 1 m above
            node._on_odom(odometry(k * STEP_NS))
        attitudes = sent(node, 'attitude_setpoint_quaternion')
        thrusts = sent(node, 'thrust_setpoint')
        assert len(attitudes) == len(thrusts) == 2  # 50 Hz: the odoms at 0 and 20 ms
        assert [m.header.stamp.nanosec for m in thrusts] == [0, 5 * STEP_NS]
        assert attitudes[0].header.frame_id == 'odom'
        assert thrusts[0].header.frame_id == 'base_link'
        q = attitudes[0].quaternion
        assert (q.x, q.y, q.z, q.w) == pytest.approx((0.0, 0.0, 0.0, 1.0))
        wrench = thrusts[0].wrench
        assert wrench.force.z > WEIGHT  # below the waypoint: climb
        assert (wrench.force.x, wrench.force.y, wrench.torque.x, wrench.torque.y,
                wrench.torque.z) == (0.0, 0.0, 0.0, 0.0, 0.0)  # what the controller accepts
        node._on_odom(odometry(9 * STEP_NS))  # the same state again (lockstep re-publish)
        node._on_odom(odometry(10 * STEP_NS))
        assert len(sent(node, 'thrust_setpoint')) == 3
        values = diagnostics(node)
        assert values['odom_received'] == '12' and values['updates'] == '3'
        assert values['message'].startswith('flying to waypoint 1/1 (0, 0, 1, yaw 0)')


def test_an_arrival_is_logged_published_and_in_diagnostics(ros_domain_id):
    with example_node(ros_domain_id, waypoints=[1.0, 2.0, 3.0, 0.5], dwell=0.5) as node:
        for k in range(200):  # 0.8 s at rest, 1 cm from the waypoint
            node._on_odom(odometry(k * STEP_NS, position=(1.0, 2.0, 3.01)))
        arrivals = sent(node, 'waypoint_reached')
        assert len(arrivals) == 1
        pose = arrivals[0].pose
        assert (pose.position.x, pose.position.y, pose.position.z) == (1.0, 2.0, 3.0)
        assert pose.orientation.z == pytest.approx(math.sin(0.25))
        assert arrivals[0].header.stamp.sec * NS + arrivals[0].header.stamp.nanosec == 0.5 * NS
        lines = node.log.find('waypoint 1/1 (1, 2, 3, yaw 0.5) reached at t=0.500 s: error '
                              '0.0100 m', 'info')
        assert lines and node.log.find('all 1 waypoints reached at t=0.500 s', 'info')
        values = diagnostics(node)
        assert (values['waypoints_reached'], values['finished'],
                values['last_arrival_error_m']) == ('1', 'true', '0.0100')


@pytest.mark.parametrize('kind, odom', [
    ('non-finite', lambda: odometry(0, position=(float('nan'), 0.0, 0.0))),
    ('zero orientation', lambda: odometry(0, orientation=(0.0, 0.0, 0.0, 0.0))),
    ('infinite velocity', lambda: odometry(0, velocity=(0.0, math.inf, 0.0))),
])
def test_a_bad_odom_is_refused_counted_and_the_node_goes_on(ros_domain_id, kind, odom):
    with example_node(ros_domain_id) as node:
        node._on_odom(odom())
        assert not sent(node, 'thrust_setpoint')
        warnings = node.log.find('dropped', 'warning')
        assert len(warnings) == 1 and '\n' not in warnings[0], warnings
        node._on_odom(odometry(STEP_NS))
        assert len(sent(node, 'thrust_setpoint')) == 1
        assert diagnostics(node)['odom_rejected'] == '1'


def test_the_time_base_going_back_restarts_the_dwell(ros_domain_id):
    with example_node(ros_domain_id, waypoints=[0.0, 0.0, 0.0, 0.0], dwell=0.5) as node:
        for k in range(100):  # 0.4 s inside: no arrival yet
            node._on_odom(odometry(NS + k * STEP_NS))
        node._on_odom(odometry(0))  # a restarted plant
        assert node.log.find('odom stamp went back from 1.396 s to 0.000 s', 'warning')
        for k in range(1, 100):  # another 0.4 s: the dwell started again at 0
            node._on_odom(odometry(k * STEP_NS))
        assert not sent(node, 'waypoint_reached')
        for k in range(100, 130):
            node._on_odom(odometry(k * STEP_NS))
        assert len(sent(node, 'waypoint_reached')) == 1


def test_parameters_have_descriptors_and_the_vehicle_file_is_resolved(ros_domain_id):
    with example_node(ros_domain_id) as node:
        tilt = node.describe_parameter('max_tilt')
        assert 'rad' in tilt.description
        assert (tilt.floating_point_range[0].from_value,
                tilt.floating_point_range[0].to_value) == (0.01, 1.2)
        assert node.describe_parameter('vehicle_file').read_only
        assert node.get_parameter('vehicle_file').value.endswith('os4.yaml')
        assert node.describe_parameter('waypoints').description.startswith('x, y, z [m]')


def test_run_time_changes_are_refused_with_a_reason_or_applied(ros_domain_id):
    from rclpy.parameter import Parameter
    with example_node(ros_domain_id, waypoints=[0.0, 0.0, 1.0, 0.0]) as node:
        refused = node.set_parameters([Parameter('waypoints', value=[1.0, 2.0])])[0]
        assert not refused.successful
        assert refused.reason.startswith('parameter waypoints: 2 numbers: must be x, y, z, yaw')
        both = node.set_parameters([Parameter('thrust_max_fraction', value=0.2)])[0]
        assert not both.successful and 'the weight 6.377 N must lie' in both.reason
        assert list(node.get_parameter('waypoints').value) == [0.0, 0.0, 1.0, 0.0]
        assert node.law.limits.thrust_max == pytest.approx(0.8 * node.vehicle.max_thrust)
        applied = node.set_parameters_atomically([
            Parameter('max_tilt', value=0.2), Parameter('waypoints', value=[5.0, 0.0, 1.0, 0.0,
                                                                            6.0, 0.0, 1.0, 0.0])])
        assert applied.successful
        assert node.law.gains.max_tilt == 0.2
        assert [w.x for w in node.sequencer.waypoints] == [5.0, 6.0]
        assert node.sequencer.index == 0
        assert node.log.find('new waypoints: 2, flying to the first', 'info')


def test_help_says_what_it_sends_and_lists_every_parameter(capsys):
    from quad_control.examples.position_controller_node import main
    from quad_control.examples.position_parameters import POSITION_PARAMETERS
    assert main(['--help']) == 0
    text = capsys.readouterr().out
    assert text.startswith('usage: example_position_controller')
    assert 'attitude_setpoint_quaternion and thrust_setpoint' in text
    for spec in POSITION_PARAMETERS:
        assert f'\n  {spec.name} (default ' in text, spec.name
