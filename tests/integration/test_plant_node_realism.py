"""
The plant node with the realism parameters on (issue #14): one smoke test of the wiring.

As tests/integration/test_plant_node.py, the node is built in this process in a private rclpy
Context on the test's own ROS_DOMAIN_ID and never spun; the test calls its callbacks directly
and captures what each publisher is given. In lockstep, with IMU noise and a 2 ms delay, a
battery and a fault at t = 0.01 s:

- the imu carries REP-145 covariances from the noise densities and is stamped with its
  measurement time, released (and awaited) 2 ms later; ``/clock`` says the simulated time;
- ``battery`` (sensor_msgs/BatteryState) is published, its voltage sagging under the load;
- the fault's start is logged and reaches /diagnostics at once (WARN while it is active);
- a bag of what it published reads back with the battery's sag and the fault's start;
- in realtime every sample that left the delay line is published, covariances filled;
- a bad realism parameter is a one-line error naming it.
"""

from __future__ import annotations

from typing import Any

from node_harness import plant
import pytest

pytestmark = pytest.mark.integration

ROTORS = ('rotor_1', 'rotor_2', 'rotor_3', 'rotor_4')
NS = 1_000_000_000
REALISM = {
    'realism.seed': 3,
    'realism.imu.gyroscope_noise_density': 1.7e-4,
    'realism.imu.accelerometer_noise_density': 2.0e-3,
    'realism.imu.delay': 0.002,
    'realism.battery.enabled': True,
    'realism.faults': '[{kind: efficiency, motor: 2, start: 0.01, scale: 0.8}]',
}


def take(node: Any, topic: str) -> list[Any]:
    """Return the messages published on ``topic`` since the last call (others kept)."""
    found = [m for t, m in node.captured if t.endswith(topic)]
    node.captured[:] = [(t, m) for t, m in node.captured if not t.endswith(topic)]
    return found


def command_bytes(stamp_ns: int, volts: float) -> bytes:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    message = JointState(name=list(ROTORS), effort=[volts] * 4)
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
    return serialize_message(message)


def stamp_ns(message: Any) -> int:
    return message.header.stamp.sec * NS + message.header.stamp.nanosec


def test_lockstep_plant_with_realism(ros_domain_id: int) -> None:
    with plant(ros_domain_id, time_mode='lockstep', min_subscribers=0, **REALISM) as node:
        node._lockstep_watchdog()  # starts: holds hover 2 ms, then publishes the sample of t=0
        imu = take(node, 'imu')
        assert [stamp_ns(m) for m in imu] == [0]
        dt = 0.002  # the publish (= IMU) period
        assert imu[0].angular_velocity_covariance[0] == pytest.approx((1.7e-4) ** 2 / dt)
        assert imu[0].linear_acceleration_covariance[4] == pytest.approx((2.0e-3) ** 2 / dt)
        assert imu[0].angular_velocity.x != 0.0  # noise (the truth is zero at rest)
        clocks = [m.clock.sec * NS + m.clock.nanosec for m in take(node, '/clock')]
        assert clocks == [2_000_000], 'clock: simulated time, 2 ms past the sample'
        for k in range(60):  # answer each sample: the next one is 2 ms later
            node._on_command_raw(command_bytes(k * 2_000_000, 8.0))
            assert [stamp_ns(m) for m in take(node, 'imu')] == [(k + 1) * 2_000_000]
        assert node.sim.time_ns == 122_000_000
        batteries = take(node, 'battery')
        assert batteries and batteries[0].voltage > 11.0
        assert batteries[-1].voltage < batteries[0].voltage - 0.05, 'no sag under 8 V'
        assert batteries[-1].current < 0.0  # discharging (BatteryState sign)
        warnings = node.log.find('fault 0 start at t=0.010 s: motor 2 efficiency', 'warning')
        assert len(warnings) == 1
        arrays = take(node, '/diagnostics')
        assert arrays, 'the fault start did not publish /diagnostics at once'
        status = arrays[-1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert ord(status.level) == 1 and 'motor fault: motor 2 efficiency' in status.message
        assert values['faults_active'] == 'motor 2 efficiency torque x0.8'
        assert values['last_fault_event'].startswith('fault 0 start at t=0.010 s')
        node._publish_diagnostics()
        values = {kv.key: kv.value for kv in take(node, '/diagnostics')[-1].status[0].values}
        assert float(values['battery_voltage']) == pytest.approx(
            node.sim.realism.battery_fields().voltage, abs=1e-3)
        assert values['fault_events'] == '1' and values['realism'] == 'imu, battery, faults'


def test_the_bag_of_a_realism_plant_shows_battery_and_fault(
        ros_domain_id: int, tmp_path: Any) -> None:
    """What the plant published, as a recorder writes it, analysed: battery and fault events."""
    from quad_msgs_util.analysis import analyze_bag
    from quad_msgs_util.bag.bag_writer import BagWriter, offered_qos
    from rclpy.serialization import serialize_message
    with plant(ros_domain_id, time_mode='lockstep', min_subscribers=0, **REALISM) as node:
        node._lockstep_watchdog()
        for k in range(60):
            node._on_command_raw(command_bytes(k * 2_000_000, 8.0))
        node._publish_diagnostics()
        published = list(node.captured)
    bag = tmp_path / 'bag'
    with BagWriter(bag) as writer:
        topics = {}
        for topic, message in published:
            if topic not in topics:
                msgtype = type(message).__module__.split('.')[0] + '/msg/' + type(message).__name__
                topics[topic] = writer.add_topic(topic, msgtype, [offered_qos()])
            stamp = message.header.stamp if hasattr(message, 'header') else message.clock
            writer.write(topics[topic], stamp.sec * NS + stamp.nanosec, serialize_message(message))
    metrics = analyze_bag(bag, mode='step')
    assert metrics['battery']['min_voltage'] < 12.2 and metrics['battery']['final_percentage'] < 1
    assert metrics['battery']['limited_steps'] == 0
    assert metrics['fault_events'] == ['fault 0 start at t=0.010 s: motor 2 efficiency torque '
                                       'x0.8']


def test_realtime_plant_publishes_the_measured_states(ros_domain_id: int) -> None:
    import time
    with plant(ros_domain_id, **REALISM) as node:
        for _ in range(5):
            time.sleep(0.02)
            node._realtime_tick()
        imu = take(node, 'imu')
        stamps = [stamp_ns(m) for m in imu]
        assert len(imu) >= 10 and stamps == sorted(stamps)  # every sample that left the line
        assert all(m.angular_velocity_covariance[0] > 0.0 for m in imu)
        assert take(node, 'battery') and node.sim.realism.fault_events  # fault at 0.01 s


@pytest.mark.parametrize('name, value, reason', [
    ('realism.imu.delay', 0.0025, 'parameter realism.imu.delay = 0.0025 s: must be a whole '
     'number'),
    ('realism.faults', '[{kind: dead, motor: 7, start: 1.0}]',
     'parameter realism.faults[0].motor = 7: must be an integer >= 1 and <= 4'),
    ('realism.faults', '[{kind: dead', 'parameter realism.faults: not a YAML list of faults'),
])
def test_bad_realism_parameter_is_one_line(ros_domain_id: int, name: str, value: Any,
                                           reason: str) -> None:
    with pytest.raises(ValueError) as raised:
        with plant(ros_domain_id, **{name: value}):
            pass
    assert str(raised.value).startswith(reason) and '\n' not in str(raised.value)
