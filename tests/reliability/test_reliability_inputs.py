"""
Reliability, part 1: bad input and bad parameters never crash a node or reach the motors.

In-process (the nodes are built in this process, in a private rclpy Context on the test's own
ROS_DOMAIN_ID, and never spun: the tests call the subscriber callbacks and timers directly and
capture what each publisher is given):

- property-based (hypothesis, 50 examples per callback, a smoke of the node's paths): controller
  ``imu`` / ``attitude_setpoint`` / ``attitude_trajectory`` (as raw bytes where the
  subscription is raw) get random and extreme messages (NaN, Inf, huge, subnormal, empty and
  odd-length arrays, random and duplicate names, random stamps); nothing raises, every number
  published is finite, a bad message is counted with its reason in ``last_error``, and the
  controller still answers a good IMU message with a finite command afterwards.

The controller's rules (each kind of bad input, the stale state, the stamp and size bounds) are
unit-tested without ROS in quad_control/test/test_input_guard.py, with a smoke of each node path,
run-time
parameters and the hostile inputs of issue #12 in tests/integration/test_controller_node.py.
The plant's motor commands, failsafe and parameters are unit-tested without ROS in
quad_plant/test/test_plant_supervisor.py, with a smoke test of each node path in
tests/integration/test_plant_node.py.

As processes: every bad start-up parameter is one line on stderr starting ``error: parameter``,
exit code 2, no traceback.
"""

from __future__ import annotations

import array
from contextlib import contextmanager
import math
import os
from typing import Any, Iterator

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
import ros_processes

launcher = ros_processes.launcher  # fixture

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
AXES = ('roll', 'pitch', 'yaw')
# Per callback: a smoke of the node's paths; the rules themselves get 300 examples each
# without ROS in quad_control/test/test_input_guard.py.
EXAMPLES = int(os.environ.get('QUAD_PROPERTY_EXAMPLES', '50'))
# derandomize: the examples are a fixed function of the test (and of EXAMPLES), so a run in CI
# cannot draw a sample without the rejected (or accepted) messages the tests count; the soak
# raises EXAMPLES and so draws a different, larger sample.
PROPERTY = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# -- strategies ----------------------------------------------------------------------------
EXTREMES = [0.0, -0.0, 1.0, -1.0, math.pi, -math.pi, 1.3, 1.5, 2.0, 1e6, -1e6, 1e300, -1e300,
            1.7976931348623157e308, -1.7976931348623157e308, 5e-324, math.nan, math.inf,
            -math.inf]
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(EXTREMES),
                    st.floats(-10.0, 10.0))
small = st.floats(-1.0, 1.0)
int32 = st.integers(-2**31, 2**31 - 1)
uint32 = st.integers(0, 2**32 - 1)
stamps = st.tuples(st.one_of(int32, st.integers(0, 2**31 - 1)), uint32)
names = st.one_of(st.sampled_from(ROTORS + AXES + ('', 'rotor_5', 'ROLL', 'x')),
                  st.text(max_size=12))


def float_lists(max_size: int = 8) -> Any:
    return st.lists(numbers, max_size=max_size)


def _stamp(message: Any, stamp: tuple[int, int]) -> None:
    message.header.stamp.sec, message.header.stamp.nanosec = stamp


def unit_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


@st.composite
def imu_messages(draw: Any) -> Any:
    """Random Imu: unit, scaled, zero and garbage quaternions; sane and absurd rates."""
    from sensor_msgs.msg import Imu
    message = Imu()
    _stamp(message, draw(stamps))
    kind = draw(st.sampled_from(['unit', 'scaled', 'random']))
    if kind == 'random':
        quaternion = draw(st.tuples(numbers, numbers, numbers, numbers))
    else:
        quaternion = unit_quaternion(*draw(st.tuples(
            st.floats(-math.pi, math.pi), st.floats(-1.56, 1.56), st.floats(-math.pi, math.pi))))
        if kind == 'scaled':
            scale = draw(st.one_of(st.floats(0.0, 3.0), st.sampled_from([0.0, 1e-200, 1e200])))
            quaternion = tuple(v * scale for v in quaternion)
    o = message.orientation
    o.x, o.y, o.z, o.w = quaternion
    rate = st.one_of(numbers, st.floats(-50.0, 50.0))
    w = message.angular_velocity
    w.x, w.y, w.z = draw(st.tuples(rate, rate, rate))
    a = message.linear_acceleration
    a.x, a.y, a.z = draw(st.tuples(numbers, numbers, numbers))
    return message


@st.composite
def setpoints(draw: Any) -> Any:
    from geometry_msgs.msg import Vector3Stamped
    message = Vector3Stamped()
    _stamp(message, draw(stamps))
    v = message.vector
    values = list(draw(st.tuples(numbers, numbers, numbers)))
    if draw(st.booleans()):  # one axis surely non-finite, so both outcomes are drawn often
        values[draw(st.integers(0, 2))] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    v.x, v.y, v.z = values
    return message


@st.composite
def trajectories(draw: Any) -> Any:
    """Random JointTrajectories, and well-formed ones (so the accepting path runs too)."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    message = JointTrajectory()
    _stamp(message, draw(stamps))
    if draw(st.booleans()):  # well-formed, small angles
        axes = draw(st.lists(st.sampled_from(AXES), min_size=1, max_size=3, unique=True))
        count = draw(st.integers(1, 6))
        steps = draw(st.lists(st.integers(1, 2 * 10**9), min_size=count, max_size=count))
        rates = draw(st.booleans())
        total = 0
        for step in steps:
            total += step
            point = JointTrajectoryPoint()
            point.positions = draw(st.lists(small, min_size=len(axes), max_size=len(axes)))
            if rates:
                point.velocities = draw(st.lists(small, min_size=len(axes),
                                                 max_size=len(axes)))
            point.time_from_start = Duration(sec=total // 10**9, nanosec=total % 10**9)
            message.points.append(point)
        message.joint_names = axes
        return message
    message.joint_names = draw(st.lists(names, max_size=4))
    for _ in range(draw(st.integers(0, 5))):
        point = JointTrajectoryPoint()
        point.positions = draw(float_lists(4))
        point.velocities = draw(float_lists(4))
        point.accelerations = draw(float_lists(2))
        point.time_from_start = Duration(sec=draw(int32), nanosec=draw(uint32))
        message.points.append(point)
    return message


# -- in-process nodes ------------------------------------------------------------------------
@contextmanager
def private_context(domain_id: int) -> Iterator[Any]:
    """Yield an rclpy Context of this test only, on its own domain."""
    rclpy = pytest.importorskip('rclpy')
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


class Capture:
    """
    Replaces ``publish`` of every publisher of a node: messages are kept, not sent.

    Serialized messages (what the nodes publish on the control loop) are kept deserialized
    with rclpy, which checks they are the standard type. Every publisher reports one
    subscriber, so that lazy publishers publish everything.
    """

    def __init__(self, node: Any) -> None:
        from rclpy.publisher import Publisher
        self.messages: list[tuple[str, Any]] = []
        for publisher in list(vars(node).values()):
            if isinstance(publisher, Publisher):
                publisher.publish = self._keeper(publisher)
                publisher.get_subscription_count = lambda: 1

    def _keeper(self, publisher: Any) -> Any:
        from rclpy.serialization import deserialize_message
        topic, msg_type = publisher.topic_name, publisher.msg_type

        def keep(message: Any) -> None:
            if isinstance(message, bytes):
                message = deserialize_message(message, msg_type)
            assert isinstance(message, msg_type), (topic, type(message))
            self.messages.append((topic, message))
        return keep

    def take(self) -> list[tuple[str, Any]]:
        """Return and forget what was published since the last call."""
        out, self.messages = self.messages, []
        return out

    def on(self, topic: str) -> list[Any]:
        """Messages kept (and not yet taken) on topics ending in ``topic``."""
        return [m for t, m in self.messages if t.endswith(topic)]


def non_finite(message: Any, path: str = '') -> list[str]:
    """Paths of every float field (nested, in arrays) of ``message`` that is NaN or Inf."""
    bad = []
    for field in message.get_fields_and_field_types():
        value = getattr(message, field)
        where = f'{path}.{field}' if path else field
        if isinstance(value, float):
            if not math.isfinite(value):
                bad.append(f'{where}={value}')
        elif hasattr(value, 'get_fields_and_field_types'):
            bad.extend(non_finite(value, where))
        elif isinstance(value, (list, tuple, array.array, np.ndarray)):
            for index, item in enumerate(value):
                if isinstance(item, (float, np.floating)):
                    if not math.isfinite(item):
                        bad.append(f'{where}[{index}]={item}')
                elif hasattr(item, 'get_fields_and_field_types'):
                    bad.extend(non_finite(item, f'{where}[{index}]'))
    return bad


def assert_all_finite(published: list[tuple[str, Any]], context: Any = '') -> None:
    for topic, message in published:
        bad = non_finite(message)
        assert not bad, f'{topic} published non-finite {bad} after {context}'


def diagnostic_values(published: list[tuple[str, Any]]) -> dict[str, str]:
    """Key/values of the last DiagnosticArray among ``published`` (its status 0)."""
    arrays = [m for t, m in published if t == '/diagnostics']
    assert arrays, 'no /diagnostics published'
    status = arrays[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    values['level'] = int.from_bytes(status.level, 'little') if isinstance(
        status.level, bytes) else int(status.level)
    values['message'] = status.message
    return values


def plant_node(context: Any, **parameters: Any) -> Any:
    from quad_plant.plant_node import make_plant
    from rclpy.parameter import Parameter
    return make_plant(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in parameters.items()])


def controller_node(context: Any, **parameters: Any) -> Any:
    from quad_control.controller_node import make_controller
    from rclpy.parameter import Parameter
    return make_controller(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in parameters.items()])


class ImuSource:
    """Good IMU messages at 500 Hz stamps, level attitude (what the plant publishes)."""

    def __init__(self) -> None:
        self.stamp_ns = 1_000_000_000_000

    def state(self, roll: float = 0.0,
              rates: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Any:
        from sensor_msgs.msg import Imu
        self.stamp_ns += 2_000_000
        message = Imu()
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(self.stamp_ns, 10**9)
        o = message.orientation
        o.x, o.y, o.z, o.w = unit_quaternion(roll, 0.0, 0.0)
        w = message.angular_velocity
        w.x, w.y, w.z = rates
        return message


def serialize_message(message: Any) -> bytes:
    """CDR bytes of a message, as a raw subscription hands them to the nodes."""
    from rclpy.serialization import serialize_message as serialize
    return serialize(message)


def good_command(voltage: float = 6.0) -> Any:
    from sensor_msgs.msg import JointState
    message = JointState()
    message.name = list(ROTORS)
    message.effort = [voltage] * 4
    return message


def _diagnostics_now(node: Any, capture: Capture) -> list[tuple[str, Any]]:
    node._publish_diagnostics()
    return capture.take()


# -- property-based: nothing raises, nothing non-finite goes out --------------------------------
@pytest.mark.integration
def test_controller_callbacks_property(ros_domain_id: int) -> None:
    """imu, attitude_setpoint and attitude_trajectory (raw bytes where raw): random messages."""
    with private_context(ros_domain_id) as context:
        node = controller_node(context)
        capture = Capture(node)
        source = ImuSource()

        def still_controls(after: Any) -> None:
            updates = node.updates
            node._on_imu_raw(serialize_message(source.state()))
            node._check_stale()
            node._publish_diagnostics()
            published = capture.take()
            assert_all_finite(published, after)
            assert node.updates == updates + 1, f'no command for a good IMU after {after}'
            commands = [m for t, m in published if t.endswith('motor_command')]
            assert len(commands) == 1 and len(commands[0].effort) == 4

        try:
            def imu_raw(message: Any) -> None:
                node._on_imu_raw(serialize_message(message))  # what the subscription gets

            def trajectory_raw(message: Any) -> None:
                node._on_trajectory_raw(serialize_message(message))

            for name, callback, strategy in (('imu', imu_raw, imu_messages()),
                                             ('setpoint', node._on_setpoint, setpoints()),
                                             ('trajectory', trajectory_raw, trajectories())):
                outcomes = {'accepted': 0, 'rejected': 0}

                @PROPERTY
                @given(message=strategy)
                def check(message: Any) -> None:
                    rejected = dict(node.guard.rejected)
                    callback(message)
                    published = capture.take()
                    assert_all_finite(published, message)
                    if node.guard.rejected != rejected:
                        outcomes['rejected'] += 1
                        assert node.guard.last_error.startswith(f'rejected {name} ('), \
                            node.guard.last_error
                    else:
                        outcomes['accepted'] += 1
                    still_controls(message)
                check()
                print(f'{name}: {outcomes}')
                assert min(outcomes.values()) >= max(2, EXAMPLES // 50), (name, outcomes)
            values = diagnostic_values(_diagnostics_now(node, capture))
            for source_name in ('imu', 'setpoint', 'trajectory'):
                kinds = sum(int(v) for k, v in values.items()
                            if k.startswith(f'rejected_{source_name}_'))
                assert kinds == int(values[f'rejected_{source_name}']) > 0, values
        finally:
            node.destroy_node()


# -- start-up parameters, as processes -----------------------------------------------------------
def _startup_cases(tmp: Any) -> dict[str, tuple[str, str, str]]:
    broken = tmp / 'broken.yaml'
    broken.write_text('name: [unclosed\n')
    vehicle = tmp / 'vehicle.yaml'
    vehicle.write_text('name: os4\nmass: -1.0\n')
    return {
        'controller unknown law': ('controller_node', 'controller:=bang_bang', 'controller'),
        'controller negative gain': ('controller_node', 'k1:=-0.5', 'k1'),
        'controller integer gain': ('controller_node', 'k2:=1', 'k2'),
        'controller fuzzy missing': ('controller_node', f'fuzzy_file:={tmp}/none.yaml',
                                     'fuzzy_file'),
        'controller fuzzy malformed': ('controller_node', f'fuzzy_file:={broken}', 'fuzzy_file'),
        'controller vehicle missing': ('controller_node', f'vehicle_file:={tmp}/none.yaml',
                                       'vehicle_file'),
        'controller vehicle malformed': ('controller_node', f'vehicle_file:={vehicle}',
                                         'vehicle_file'),
        'controller max_tilt range': ('controller_node', 'max_tilt:=2.0', 'max_tilt'),
        'plant vehicle missing': ('plant_node', f'vehicle_file:={tmp}/none.yaml',
                                  'vehicle_file'),
        'plant vehicle malformed': ('plant_node', f'vehicle_file:={broken}', 'vehicle_file'),
        'plant failsafe': ('plant_node', 'failsafe:=parachute', 'failsafe'),
        'plant rate': ('plant_node', 'publish_rate:=333.0', 'publish_rate'),
        'plant timeout range': ('plant_node', 'command_timeout:=0.0', 'command_timeout'),
    }


@pytest.mark.integration
def test_bad_startup_parameters_one_line_exit_2(launcher: Any, install_exe: Any,
                                                tmp_path: Any) -> None:
    cases = _startup_cases(tmp_path)
    processes = {}
    for what, (exe, param, _) in cases.items():  # all at once: about 3 s in all
        pkg = 'quad_plant' if exe == 'plant_node' else 'quad_control'
        processes[what] = launcher.start(what, [install_exe(pkg, exe), '--ros-args', '-p',
                                                param])
    for what, (exe, param, name) in cases.items():
        processes[what].assert_parameter_refused(name, f'{exe} -p {param}')


@pytest.mark.integration
def test_malformed_ros_arguments_one_line_exit_2(launcher: Any, install_exe: Any) -> None:
    """``-p`` without ``:=value`` (and a prefix rcl cannot parse): rcl's reason, no traceback."""
    cases = {'plant_node': ('quad_plant', ['-p', 'k3']),
             'controller_node': ('quad_control', ['-p', 'k1=0.1']),
             'attitude_sim': ('quad_control', ['-p', 'uav1/controller:k1:=0.1'])}
    processes = {exe: launcher.start(f'{exe} bad args', [install_exe(pkg, exe), '--ros-args',
                                                         *args])
                 for exe, (pkg, args) in cases.items()}
    for exe, process in processes.items():
        assert process.wait(60.0) == 2, process.describe()
        ours = [line for line in process.stderr.splitlines()
                if line.startswith('error: invalid ROS arguments: ')]
        assert len(ours) == 1 and 'parameter override rule' in ours[0], process.describe()
        assert 'Traceback' not in process.text(), process.describe()


@pytest.mark.integration
def test_attitude_sim_bad_node_parameter_one_line_exit_2(launcher: Any,
                                                         install_exe: Any) -> None:
    process = launcher.start('attitude_sim bad gain', [
        install_exe('quad_control', 'attitude_sim'), '--ros-args', '-p', 'controller:k1:=-0.5'])
    assert process.wait(60.0) == 2, process.describe()
    lines = [line for line in process.stderr.splitlines() if line.strip()]
    assert lines == ['error: parameter k1 = -0.5: out of range [1e-06, 100.0]'], \
        process.describe()


# -- a signal while a callback publishes -----------------------------------------------------
@pytest.mark.integration
def test_publish_after_context_shutdown_is_a_clean_stop(ros_domain_id: int) -> None:
    """
    Stop cleanly when the signal handler shuts the context down during a publish.

    rclpy's signal handler shuts the context down while a callback may be publishing.
    The publish then raises RCLError ("publisher's context is invalid"); the nodes turn that
    into ExternalShutdownException, which run_node treats as the normal stop (exit 0), instead
    of a traceback and exit code 1 (seen with SIGTERM before the fix).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    with private_context(ros_domain_id) as context:
        plant = plant_node(context)
        controller = controller_node(context)
        plant._on_command(good_command())
        rclpy.shutdown(context=context)
        with pytest.raises(ExternalShutdownException):
            plant._realtime_tick()
        with pytest.raises(ExternalShutdownException):
            plant._publish_diagnostics()
        with pytest.raises(ExternalShutdownException):
            controller._on_imu(ImuSource().state())
        with pytest.raises(ExternalShutdownException):
            controller._publish_diagnostics()


@pytest.mark.integration
def test_bytes_that_are_no_message_are_rejected_as_malformed(ros_domain_id: int) -> None:
    """Raw subscriptions get bytes: truncated or foreign ones are counted, never raised."""
    import random
    with private_context(ros_domain_id) as context:
        plant, controller = plant_node(context), controller_node(context)
        Capture(plant)
        Capture(controller)
        rng = random.Random(7)
        from quad_msgs_util.ros.cdr_codec import ImuEncoder, JointStateEncoder
        # Exactly one message each (rclpy's serialize_message may add trailing bytes).
        good_state = ImuEncoder('base_link').encode(10**12, (0.0, 0.0, 0.0, 1.0),
                                                    (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
        # Stamped now: the plant ignores a command older than command_timeout.
        good_cmd = JointStateEncoder(ROTORS).encode(plant.get_clock().now().nanoseconds,
                                                    [0.0] * 4, [6.5] * 4)
        try:
            garbage = [b'', b'\x00', bytes(rng.randrange(256) for _ in range(200))]
            for data in garbage + [good_state[:n] for n in range(0, len(good_state), 3)]:
                controller._on_imu_raw(data)
            for data in garbage + [good_cmd[:n] for n in range(0, len(good_cmd), 3)]:
                plant._on_command_raw(data)
            assert controller.guard.rejected_kinds['imu_malformed'] > len(garbage)
            assert plant.supervisor.rejected['malformed'] > len(garbage)
            assert controller.updates == 0 and plant.supervisor.commands_received == 0
            controller._on_imu_raw(good_state)
            plant._on_command_raw(good_cmd)
            assert controller.updates == 1
            # A stamp whose nanosec field carries it past int32 seconds (found by the soak's
            # 2000-example run): the command could not echo it; rejected, nothing raised.
            overflow = ImuSource().state()
            overflow.header.stamp.sec, overflow.header.stamp.nanosec = 2**31 - 2, 2 * 10**9
            controller._on_imu_raw(serialize_message(overflow))
            assert controller.guard.rejected_kinds['imu_stamp'] == 1 and controller.updates == 1
            # Not classic CDR (an XCDR2 header): left to rclpy's deserializer, which reads it.
            controller._on_imu_raw(b'\x00\x07\x00\x00' + good_state[4:])
            assert controller.updates == 2
            assert plant.supervisor.commands_received == 1
            assert plant.supervisor.voltages == [6.5] * 4
        finally:
            plant.destroy_node()
            controller.destroy_node()
