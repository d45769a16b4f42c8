"""
Helpers of the in-process node tests: a node's publishes captured, its log kept.

Shared by tests/integration/test_plant_node.py, tests/integration/test_controller_node.py and
tests/reliability/test_reliability_inputs.py, so that each node is observed the same way:

- :func:`capture` replaces every publisher's ``publish`` of a node with one that keeps
  (topic, message), serialized messages (what the control loop publishes) deserialized with
  rclpy; every publisher reports one subscriber, so that lazy publishers publish everything.
- :class:`LogCapture` stands in for a node's logger and keeps (level, text).
"""

from __future__ import annotations

from typing import Any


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
