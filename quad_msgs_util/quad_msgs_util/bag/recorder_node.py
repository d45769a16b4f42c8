"""
rclpy recorder node: raw (still serialized) subscriptions written straight into a BagWriter.

Topics are discovered periodically, so publishers that start late are picked up. Each topic is
subscribed once, with QoS adapted to the publishers seen at that moment (see
:mod:`quad_msgs_util.bag.recording_qos`), and recorded with the receive time on the node clock
(simulated time under ``use_sim_time``), as rosbag2 does; header stamps stay inside the data.
Receive times never go backwards (:mod:`quad_msgs_util.bag.receive_time`): a rogue ``/clock``
that runs back is warned about once and counted, and cannot stretch the bag's duration.

A failed bag write (a full disk) ends the recording: :attr:`RecorderNode.error` holds the
one-line reason, ``done`` completes, and no callback raises into the executor.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Sequence

from quad_msgs_util.bag.bag_writer import BagWriter, BagWriterError
from quad_msgs_util.bag.receive_time import ReceiveTimes
from quad_msgs_util.bag.recording_qos import (
    is_compatible,
    qos_from_policies,
    subscription_qos_for,
    SubscriptionQos,
)
from quad_msgs_util.bag.topic_selection import resolve_name, select_topics
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future


def message_class(msgtype: str) -> Any:
    """Import the rclpy message class of ``pkg/msg/Name``."""
    pkg, sub, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


def _duration_ns(duration: Any) -> int:
    return int(getattr(duration, 'nanoseconds', 0))


def offered_profiles(node: Node, topic: str) -> list[Any]:
    """Return the publishers' offered QoS of ``topic`` as rosbags Qos objects."""
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        p = info.qos_profile
        out.append(qos_from_policies(
            p.history.value, p.depth, p.reliability.value, p.durability.value,
            _duration_ns(p.deadline), _duration_ns(p.lifespan), p.liveliness.value,
            _duration_ns(p.liveliness_lease_duration), p.avoid_ros_namespace_conventions))
    return out


def to_qos_profile(sub: SubscriptionQos) -> QoSProfile:
    """Convert subscription policies to an rclpy QoSProfile (keep-last ``depth``)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=sub.depth,
        reliability=(ReliabilityPolicy.RELIABLE if sub.reliability == 'reliable'
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if sub.durability == 'transient_local'
                    else DurabilityPolicy.VOLATILE),
    )


class RecorderNode(Node):
    """Record ``topics`` (names, relative ones resolved in the node namespace) or all topics."""

    def __init__(
        self,
        writer: BagWriter,
        topics: Sequence[str] | None = None,
        *,
        duration: float | None = None,
        use_sim_time: bool = False,
        discovery_period: float = 0.5,
        depth: int = 1000,
        include_hidden: bool = False,
        node_name: str = 'recorder',
    ) -> None:
        """Set up discovery, flushing and the optional ``duration`` limit (wall seconds)."""
        super().__init__(
            node_name,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, use_sim_time)])
        self.writer = writer
        self.depth = depth
        self.include_hidden = include_hidden
        ns = self.get_namespace()
        self.wanted: set[str] | None = (
            None if topics is None else {self._resolve(t, ns) for t in topics})
        self.subscription_qos: dict[str, SubscriptionQos] = {}
        self._subs: dict[str, Any] = {}
        self._warned: set[str] = set()
        self.receive_times = ReceiveTimes()
        self._clock_warned = False
        self.error: BagWriterError | None = None
        self.done = Future()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery_period, self.discover, clock=steady)
        self.create_timer(min(0.1, writer.flush_period / 2), self._flush_if_due, clock=steady)
        if duration is not None:
            self._stop_timer = self.create_timer(duration, self._stop, clock=steady)
        self.discover()

    def _resolve(self, topic: str, ns: str) -> str:
        try:
            return self.resolve_topic_name(topic)
        except Exception:  # noqa: B902 - older rclpy or an invalid name: plain resolution
            return resolve_name(topic, ns)

    def _stop(self) -> None:
        if not self.done.done():
            self.done.set_result(True)

    def _writer_failed(self, err: BagWriterError) -> None:
        """Stop recording after a failed bag write (logged once by the caller of spin)."""
        if self.error is None:
            self.error = err
        self._stop()

    def _flush_if_due(self) -> None:
        if self.error is not None:
            return
        try:
            self.writer.flush_if_due()
        except BagWriterError as err:
            self._writer_failed(err)

    def _warn_once(self, text: str) -> None:
        if text not in self._warned:
            self._warned.add(text)
            self.get_logger().warning(text)

    def discover(self) -> None:
        """Subscribe to new matching topics; warn about publishers that cannot be reached."""
        if self.error is not None:
            return
        graph = self.get_topic_names_and_types()
        new, warnings = select_topics(graph, self.wanted, set(self._subs), self.include_hidden)
        for text in warnings:
            self._warn_once(text)
        for name, msgtype in new:
            offers = offered_profiles(self, name)
            if not offers:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            self._subscribe(name, msgtype, offers)
        for name, sub in self.subscription_qos.items():
            for offer in offered_profiles(self, name):
                if not is_compatible(sub, offer):
                    self._warn_once(
                        f'a publisher on {name} offers {offer.reliability.name.lower()}/'
                        f'{offer.durability.name.lower()}, incompatible with the recording '
                        f'subscription {sub.reliability}/{sub.durability}: its data is missed')

    def _subscribe(self, name: str, msgtype: str, offers: list[Any]) -> None:
        try:
            cls = message_class(msgtype)
            conn = self.writer.add_topic(name, msgtype, offers)
        except (ImportError, AttributeError, ValueError, BagWriterError) as err:
            if self.writer.error is not None:
                self._writer_failed(self.writer.error)
                return
            self._warn_once(f'cannot record {name} ({msgtype}): {err}')
            self._subs[name] = None
            return
        sub = subscription_qos_for(offers, self.depth)
        self.subscription_qos[name] = sub
        self._subs[name] = self.create_subscription(
            cls, name, self._make_callback(conn), to_qos_profile(sub), raw=True)
        self.get_logger().info(
            f'recording {name} [{msgtype}] {sub.reliability}/{sub.durability}')

    def _make_callback(self, conn: Any) -> Callable[[bytes], None]:
        write = self.writer.write
        clock = self.get_clock()
        times = self.receive_times

        def callback(data: bytes) -> None:
            if self.error is not None:
                return
            t_ns = times.stamp(clock.now().nanoseconds)
            if times.backward_jumps and not self._clock_warned:
                self._warn_clock()
            try:
                write(conn, t_ns, data)
            except BagWriterError as err:
                self._writer_failed(err)
        return callback

    def _warn_clock(self) -> None:
        """Warn (once) that the clock went backwards and what the messages are stamped with."""
        self._clock_warned = True
        held, to_ns = self.receive_times.first_jump
        source = '/clock' if self.get_parameter('use_sim_time').value else 'the clock'
        self.get_logger().warning(
            f'{source} went backwards by {(held - to_ns) * 1e-9:.3f} s (to {to_ns * 1e-9:.3f} s): '
            f'messages get the latest recorded time ({held * 1e-9:.3f} s) until it passes that '
            'again (counted; warned once)')

    @property
    def recorded_topics(self) -> list[str]:
        """Return the topics being recorded."""
        return [n for n, s in self._subs.items() if s is not None]
