"""
Publish one message; say "sent" only once a matched reader has it (setpoint, trajectory CLIs).

``ros2 topic pub --once -w 1`` publishes as soon as its writer has matched one reader. That
match is only the writer's side of discovery: the reader matches the writer when its own
participant has read the writer's announcement, which can come later, and a best-effort
reader (the controller's inputs are best effort, so any publisher matches) drops everything
a writer sends before that. The message was then lost while the tool said it was sent.

:func:`deliver` closes that window, within one bounded wait:

1. wait until ``subscribers`` readers are matched on our side;
2. for every reader's node, call one of its parameter services (``get_parameter_types``)
   and wait for the answer. The answer proves the reader's participant has read our
   participant's announcements of the service client's request writer, which come after our
   topic writer's in the same reliable, in-order announcement stream (Fast DDS's SEDP
   publications writer): so the reader has matched our writer too. A reader whose node
   has no parameter services (a non-ROS 2 reader, a node started without them) gets a
   fixed :data:`SETTLE` s after it was seen instead, as before;
3. publish: ``copies`` times a few ms apart for a best-effort reader when the message is
   idempotent (a setpoint: one lost on the way is made good by the next), once otherwise
   (a trajectory stamped 0 starts on receipt, and the controller does not deduplicate it:
   a second copy would restart it);
4. wait until every reliable reader has acknowledged it (``wait_for_all_acked``): that is
   delivery itself (it takes up to Fast DDS's 3 s heartbeat period; :func:`publish_when_matched`,
   for the scenario runner, which reads the controller's log anyway, skips it). A best-effort
   reader acknowledges nothing; step 2 is what is known.

Every step counts against the one ``timeout``; a miss is a :class:`Delivery` with the reason,
which the CLIs print as one line and exit 1.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
import time
from typing import Callable, Optional, Sequence

from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.node_runtime import make_executor
from rcl_interfaces.srv import GetParameterTypes
import rclpy
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy

#: Seconds a reader without parameter services is given to match our writer once seen (it
#: was the only measure before: 2 lost of 70 without it, 0 of 40 with 0.5 s on an idle host).
SETTLE = 0.5
#: Seconds between two tries of a parameter-service call that got no answer.
PING_RETRY = 0.5
#: Seconds between the copies of an idempotent message.
COPY_SPACING = 0.02
#: Seconds the process stays up after the last publish (rmw_fastrtps sends asynchronously).
LINGER = 0.2
#: How rcl names an endpoint's node before the node's discovery information has arrived.
UNKNOWN = '_NODE_NAME_UNKNOWN_'


@dataclass(frozen=True)
class Delivery:
    """What :func:`deliver` achieved: ``ok``, else ``reason`` (one line); reader counts."""

    ok: bool
    reason: str = ''
    readers: int = 0
    acknowledged: int = 0


@dataclass(frozen=True)
class _Reader:
    name: str  # the reader's node
    namespace: str
    reliable: bool

    @property
    def node(self) -> str:
        """Return the fully qualified name of the reader's node."""
        return f'{self.namespace.rstrip("/")}/{self.name}'


def deliver(node: Node, publisher: Publisher, message: object, timeout: float,
            subscribers: int = 1, copies: int = 1, acknowledged: bool = True) -> Delivery:
    """
    Publish ``message`` once every one of ``subscribers`` readers matched it both ways.

    See the module docstring for the steps. ``copies`` > 1 only for an idempotent message;
    copies go to best-effort readers only (a reliable one is sent the message once, and
    acknowledges it; ``acknowledged`` False does not wait for that). Spins ``node`` in an
    executor of its own meanwhile.
    """
    executor = make_executor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    topic = publisher.topic_name
    try:
        if not _spin_until(executor, deadline,
                           lambda: publisher.get_subscription_count() >= subscribers):
            return Delivery(False, f'no subscriber on {topic} within {timeout:g} s')
        readers = _spin_for_readers(node, executor, topic, subscribers, deadline)
        if readers is None:
            return Delivery(False, f'the subscribers of {topic} did not say which node they '
                                   f'belong to within {timeout:g} s')
        for reader in {r.node: r for r in readers}.values():
            if not _matched_both_ways(node, executor, reader, deadline):
                return Delivery(False, f'{reader.node} (subscribed to {topic}) did not answer '
                                       f'a parameter request within {timeout:g} s: it may not '
                                       'have matched this publisher yet')
        best_effort = any(not r.reliable for r in readers)
        for copy in range(copies if best_effort else 1):
            if copy:
                _spin_for(executor, COPY_SPACING)
            publisher.publish(message)
        reliable = sum(r.reliable for r in readers)
        if reliable and acknowledged:
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                return Delivery(False, f'{reliable} reliable subscriber(s) of {topic} did not '
                                       f'acknowledge the message within {timeout:g} s',
                                len(readers))
        _spin_for(executor, LINGER)
        return Delivery(True, readers=len(readers), acknowledged=reliable if acknowledged else 0)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def publish_when_matched(node: Node, publisher: Publisher, message: object,
                         timeout: float, subscribers: int = 1, copies: int = 1) -> bool:
    """Return True once ``message`` went to readers matched both ways (no ack wait)."""
    return deliver(node, publisher, message, timeout, subscribers, copies, False).ok


def publish_once_cli(argv: Sequence[str], node_name: str, msgtype: type, topic: str,
                     message: object, wait: float, sent: Callable[[str], str],
                     copies: int = 1) -> int:
    """
    Run a one-message command-line tool: deliver the message, print what was sent.

    Returns the exit code: 0 when delivered (or interrupted), 1 with a one-line error when
    no subscriber appeared or the delivery could not be confirmed within ``wait`` seconds.
    ``sent(topic_name)`` gives the line printed on success.
    """
    rclpy.init(args=list(argv))
    try:
        node = rclpy.create_node(node_name)
        publisher = node.create_publisher(msgtype, topic, topics.state_qos())
        delivery = deliver(node, publisher, message, wait, copies=copies)
        if not delivery.ok:
            print(f'error: {delivery.reason}', file=sys.stderr)
            return 1
        print(sent(publisher.topic_name))
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        rclpy.try_shutdown()


def _spin_until(executor: Executor, deadline: float, done: Callable[[], bool]) -> bool:
    """Spin until ``done()`` or the deadline; return ``done()``."""
    while not done():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.02)
    return True


def _spin_for(executor: Executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=min(0.02, max(0.0, end - time.monotonic())))


def _spin_for_readers(node: Node, executor: Executor, topic: str, count: int,
                      deadline: float) -> Optional[list[_Reader]]:
    """Return the topic's readers once ``count`` have a known node; None at the deadline."""
    readers: list[_Reader] = []

    def known() -> bool:
        readers[:] = [_Reader(info.node_name, info.node_namespace,
                              info.qos_profile.reliability == ReliabilityPolicy.RELIABLE)
                      for info in node.get_subscriptions_info_by_topic(topic)]
        return len(readers) >= count and all(r.name != UNKNOWN for r in readers)
    return readers if _spin_until(executor, deadline, known) else None


def _matched_both_ways(node: Node, executor: Executor, reader: _Reader,
                       deadline: float) -> bool:
    """
    Wait until the reader's node answers a parameter request (or SETTLE s without services).

    True once answered, or once SETTLE s have passed for a node that shows no parameter
    service; False at the deadline.
    """
    service = f'{reader.node}/get_parameter_types'
    client = node.create_client(GetParameterTypes, service)
    seen = time.monotonic()
    try:
        while time.monotonic() < deadline:
            if client.service_is_ready():
                future = client.call_async(GetParameterTypes.Request())
                if _spin_until(executor, min(deadline, time.monotonic() + PING_RETRY),
                               future.done):
                    return True
                client.remove_pending_request(future)
                continue
            if time.monotonic() - seen >= SETTLE and not _has_service(node, reader, service):
                return True
            executor.spin_once(timeout_sec=0.02)
        return False
    finally:
        node.destroy_client(client)


def _has_service(node: Node, reader: _Reader, service: str) -> bool:
    """Whether the graph shows ``service`` among the services of the reader's node."""
    try:
        services = node.get_service_names_and_types_by_node(reader.name, reader.namespace)
    except Exception:  # noqa: B902 - the node is not (or no longer) in the graph
        return False
    return any(found == service for found, _types in services)
