"""
Helpers of the node integration tests: installed executables as processes, and a probe node.

- :class:`RosProcess` is a :class:`child_process.ChildProcess` (own session, output read on
  threads, always ended: SIGINT, SIGTERM, then SIGKILL of the group) whose waits fail the test
  when they time out.
- :class:`Launcher` (the ``launcher`` fixture) starts processes for one test and stops every one
  of them when the test ends, passed or failed.
- :class:`Probe` (the ``probe`` fixture) is an rclpy node in the test process, in its own
  rclpy Context on the test's ROS_DOMAIN_ID, that records messages and spins until a condition
  holds (event-driven waits with a timeout, no fixed sleeps).
"""

from __future__ import annotations

import re
import time
from typing import Any, Callable, Optional, Pattern, Sequence, Union

from child_process import ChildProcess
import pytest

CHECK_PERIOD = 0.02  # s between evaluations of a spin_until condition


def reliable_qos(depth: int = 10000) -> Any:
    """Reliable, volatile, keep-last ``depth``: a recorder that loses nothing."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def topic_pub_qos() -> Any:
    """Return the QoS of ``ros2 topic pub`` (default): reliable, volatile, keep last 10."""
    return reliable_qos(10)


def sensor_data_qos() -> Any:
    """Return rclpy's sensor-data profile: best effort, volatile, keep last 5."""
    from rclpy.qos import qos_profile_sensor_data
    return qos_profile_sensor_data


class RosProcess(ChildProcess):
    """One executable started as a user would; waits that time out fail the test."""

    def wait_for_line(self, pattern: Union[str, Pattern[str]], timeout: float,
                      start: int = 0, spin: Optional[Callable[[], None]] = None,
                      hint: str = '') -> str:
        """
        Wait until a line (from index ``start`` on) matches ``pattern``; return it.

        ``spin`` (e.g. a probe's spin_once) is called while waiting so the test's own node
        keeps serving DDS. Fails the test on timeout (with ``hint``) or when the process
        exits first.
        """
        regex = re.compile(pattern) if isinstance(pattern, str) else pattern
        line = self.first_line(regex, timeout, start, spin)
        if line is not None:
            return line
        if not self.running():
            pytest.fail(f'{self.name} exited before printing /{regex.pattern}/\n'
                        f'{self.describe()}')
        pytest.fail(f'{self.name}: no line /{regex.pattern}/ within {timeout:g} s\n'
                    f'{hint}{chr(10) if hint else ""}{self.describe()}')

    def wait(self, timeout: float) -> int:
        """Wait for the exit (fails the test on timeout, after killing the group)."""
        code = self.wait_exit(timeout)
        if code is None:
            self.kill()
            pytest.fail(f'{self.name} did not exit within {timeout:g} s\n{self.describe()}')
        return code

    def assert_parameter_refused(self, name: str, label: str, timeout: float = 60.0) -> None:
        """
        Wait for the exit of a start with a bad parameter: 2, one stderr line, no traceback.

        The line must start ``error: parameter <name>``; ``label`` names the case in the
        printed exit code and lines.
        """
        code = self.wait(timeout)
        lines = [line for line in self.stderr.splitlines() if line.strip()]
        print(f'{label}: exit {code}: {lines}')
        assert code == 2, self.describe()
        assert len(lines) == 1 and lines[0].startswith(f'error: parameter {name}'), \
            self.describe()
        assert 'Traceback' not in self.text(), self.describe()


class Launcher:
    """Starts a test's processes; :meth:`stop_all` ends every one (the fixture calls it)."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.processes: list[RosProcess] = []

    def start(self, name: str, argv: Sequence[str],
              env: Optional[dict[str, str]] = None) -> RosProcess:
        """Start ``argv`` with the test's ROS environment (or ``env``)."""
        process = RosProcess(name, argv, dict(env or self.env))
        self.processes.append(process)
        return process

    def run(self, name: str, argv: Sequence[str], timeout: float,
            spin: Optional[Callable[[], None]] = None) -> RosProcess:
        """Start ``argv`` and wait for it to exit (spinning ``spin`` meanwhile)."""
        process = self.start(name, argv)
        deadline = time.monotonic() + timeout
        while process.running():
            if time.monotonic() > deadline:
                process.kill()
                pytest.fail(f'{name} did not exit within {timeout:g} s\n{process.describe()}')
            if spin is not None:
                spin()
            else:
                time.sleep(0.02)
        process.wait(5.0)
        return process

    def describe(self) -> str:
        """Output of every process, for assertion messages."""
        return '\n'.join(p.describe() for p in self.processes)

    def stop_all(self) -> None:
        """Stop every process started, last first."""
        for process in reversed(self.processes):
            process.stop()


class Probe:
    """A test-side rclpy node on the test's domain, in a Context of its own."""

    def __init__(self, domain_id: int, name: str = 'probe') -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def record(self, msg_type: Any, topic: str, qos: Any = None,
               convert: Optional[Callable[[Any], Any]] = None) -> list[Any]:
        """
        Subscribe ``topic`` (reliable, deep history by default); return the list it fills.

        ``convert`` turns each message into what is stored (cheap tuples keep the probe fast
        enough for 500 Hz streams on a loaded machine).
        """
        messages: list[Any] = []
        append = messages.append
        if convert is None:
            callback = append
        else:
            def callback(message: Any) -> None:
                append(convert(message))
        self.node.create_subscription(msg_type, topic, callback,
                                      reliable_qos() if qos is None else qos)
        return messages

    def spin_once(self, timeout: float = 0.02) -> None:
        """Serve one callback (or wait up to ``timeout``)."""
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, condition: Callable[[], bool], timeout: float, what: str,
                   details: Optional[Callable[[], str]] = None) -> float:
        """Spin until ``condition()``; return the seconds it took; fail after ``timeout``."""
        start = time.monotonic()
        deadline = start + timeout
        while not condition():
            now = time.monotonic()
            if now > deadline:
                pytest.fail(f'timed out after {timeout:g} s waiting for {what}\n'
                            f'{details() if details else ""}')
            # Serve callbacks for CHECK_PERIOD before evaluating the condition again.
            until = now + CHECK_PERIOD
            while time.monotonic() < until:
                self.executor.spin_once(timeout_sec=0.01)
        return time.monotonic() - start

    def spin_for(self, seconds: float) -> None:
        """Keep serving callbacks for ``seconds`` (short drains only)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def publish_when_matched(self, publisher: Any, message: Any, timeout: float,
                             subscribers: int = 1, settle: float = 0.2,
                             details: Optional[Callable[[], str]] = None) -> None:
        """
        Publish once, the way ``ros2 topic pub --once -w N`` does.

        Waits for ``subscribers`` matched subscriptions, then ``settle`` seconds so that the
        subscriber's side of the discovery (it matching our writer) has completed too.
        """
        self.spin_until(lambda: publisher.get_subscription_count() >= subscribers, timeout,
                        f'{subscribers} subscriber(s) on {publisher.topic_name}', details)
        self.spin_for(settle)
        publisher.publish(message)
        self.spin_for(0.05)

    def now_ns(self) -> int:
        """Return the probe node's ROS time [ns]."""
        return self.node.get_clock().now().nanoseconds

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def launcher(ros_env: dict[str, str]) -> Any:
    """Yield a :class:`Launcher` on the test's ROS environment; stop everything afterwards."""
    launch = Launcher(ros_env)
    try:
        yield launch
    finally:
        launch.stop_all()


@pytest.fixture
def probe(ros_env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> Any:
    """Yield a :class:`Probe` on the test's domain (ROS_DOMAIN_ID also set for this process)."""
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    node = Probe(int(ros_env['ROS_DOMAIN_ID']))
    try:
        yield node
    finally:
        node.close()
