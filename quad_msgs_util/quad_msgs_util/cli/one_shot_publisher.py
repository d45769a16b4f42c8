"""Publish one message the way ``ros2 topic pub --once -w 1`` does, and report delivery."""

from __future__ import annotations

import sys
import time
from typing import Callable, Sequence

from quad_msgs_util.ros import qos_profiles as topics
from quad_msgs_util.ros.node_runtime import make_executor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher


def publish_when_matched(node: Node, publisher: Publisher, message: object,
                         timeout: float, subscribers: int = 1, linger: float = 0.3,
                         settle: float = 0.5) -> bool:
    """
    Wait up to ``timeout`` s for ``subscribers`` matches, publish, let it drain.

    The publisher sees a subscription before the subscriber side has matched the
    publisher; a best-effort subscriber drops what arrives before that. Waiting
    ``settle`` seconds after the match closes that window (measured: 2 lost of 70
    without it, 0 of 40 with it). Returns False (nothing published) when no
    subscriber appeared in time.
    """
    executor = make_executor(context=node.context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while publisher.get_subscription_count() < subscribers:
            if time.monotonic() > deadline:
                return False
            executor.spin_once(timeout_sec=0.05)
        matched = time.monotonic() + settle
        while time.monotonic() < matched:
            executor.spin_once(timeout_sec=0.05)
        publisher.publish(message)
        end = time.monotonic() + linger
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        return True
    finally:
        executor.remove_node(node)
        executor.shutdown()


def publish_once_cli(argv: Sequence[str], node_name: str, msgtype: type, topic: str,
                     message: object, wait: float, sent: Callable[[str], str]) -> int:
    """
    Run a one-message command-line tool: publish reliably once, print what was sent.

    Returns the exit code: 0 when sent (or interrupted), 1 when no subscriber appeared
    within ``wait`` seconds. ``sent(topic_name)`` gives the line printed on success.
    """
    rclpy.init(args=list(argv))
    try:
        node = rclpy.create_node(node_name)
        publisher = node.create_publisher(msgtype, topic, topics.state_qos())
        if not publish_when_matched(node, publisher, message, wait):
            print(f'error: no subscriber on {publisher.topic_name} within {wait:g} s',
                  file=sys.stderr)
            return 1
        print(sent(publisher.topic_name))
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        rclpy.try_shutdown()
