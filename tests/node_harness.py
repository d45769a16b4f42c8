"""
Helpers of the in-process node tests: a node's publishes captured, its log kept.

Shared by tests/integration/test_plant_node.py, tests/integration/test_controller_node.py and
tests/reliability/test_reliability_inputs.py, so that each node is observed the same way:

- :func:`capture` replaces every publisher's ``publish`` of a node with one that keeps
  (topic, message), serialized messages (what the control loop publishes) deserialized with
  rclpy; every publisher reports one subscriber, so that lazy publishers publish everything.
- :class:`LogCapture` stands in for a node's logger and keeps (level, text).
- :func:`built_node` yields a node built in a Context of the test's own, its start-up log kept
  (tests/integration/test_controller_node.py, test_position_controller_node.py).
- :func:`plant` yields a plant node built in a Context of the test's own, observed both ways
  (tests/integration/test_plant_node.py and test_plant_node_realism.py).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Iterator

import pytest


def capture(node: Any) -> list[tuple[str, Any]]:
    """Replace every publisher's publish (kept, deserialized); report one subscriber each."""
    from rclpy.publisher import Publisher
    from rclpy.serialization import deserialize_message
    kept: list[tuple[str, Any]] = []
    for publisher in list(vars(node).values()):
        if isinstance(publisher, Publisher):
            def keep(message: Any, topic: str = publisher.topic_name,
                     msg_type: Any = publisher.msg_type) -> None:
                if isinstance(message, bytes):
                    message = deserialize_message(message, msg_type)
                kept.append((topic, message))
            publisher.publish = keep
            publisher.get_subscription_count = lambda: 1
    return kept


class LogCapture:
    """Stands in for a node's logger; keeps (level, text)."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def __getattr__(self, level: str) -> Any:
        def log(text: str, **_: Any) -> bool:
            self.lines.append((level, text))
            return True
        return log

    def find(self, text: str, level: str = '') -> list[str]:
        """Lines that hold ``text`` (at ``level`` only, if one is given)."""
        return [line for lv, line in self.lines if text in line and level in (lv, '')]


@contextmanager
def plant(ros_domain_id: int, **parameters: Any) -> Iterator[Any]:
    """Yield a plant node in a Context of this test only; its publishers are captured."""
    rclpy = pytest.importorskip('rclpy')
    from quad_plant.plant_node import make_plant
    from rclpy.parameter import Parameter
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        node = make_plant(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in parameters.items()])
        node.captured = capture(node)
        node.log = LogCapture()
        node.get_logger = lambda: node.log
        try:
            yield node
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@contextmanager
def built_node(node_class: Any, factory: Any, domain_id: int,
               parameters: dict[str, Any]) -> Iterator[tuple[Any, LogCapture]]:
    """
    Yield ``(node, log)``: ``factory`` (e.g. make_controller) built in a Context of its own.

    The class's ``get_logger`` is the capture while the node is built, so the start-up line is
    kept too; the node's publishes are captured in ``node.published``.
    """
    import rclpy
    from rclpy.parameter import Parameter
    log = LogCapture()
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node_class.get_logger = lambda self: log
        node = factory(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in parameters.items()])
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise
    finally:
        del node_class.get_logger
    node.published = capture(node)
    node.get_logger = lambda: log
    try:
        yield node, log
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
