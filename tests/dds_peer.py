"""
A foreign DDS participant for the confinement test (tests/reliability/test_dds_confinement.py).

Run as a script, in a network namespace of its own: it joins the domain with whatever
discovery settings its environment gives it (the test sets ROS_STATIC_PEERS to our namespace's
address), offers a reliable ``attitude_setpoint`` publisher as ``ros2 topic pub`` would,
subscribes to ``/diagnostics``, and for ``--seconds`` records what it can see of other
participants. It stops early once it has seen everything an attacker needs (``--until-matched``).
The last line of its output is one JSON object::

    {"nodes": [...], "topics": [...], "setpoint_subscribers": N, "diagnostics_received": N,
     "matched_at": seconds or null}

``nodes`` leaves out the peer itself, ``topics`` the peer's own four; ``setpoint_subscribers``
is the largest number of subscriptions its setpoint publisher matched at any moment.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any, Optional

PEER_NODE = 'foreign_peer'
OWN_TOPICS = {'/attitude_setpoint', '/diagnostics', '/rosout', '/parameter_events'}


def observe(seconds: float, until_matched: bool) -> dict[str, Any]:
    """Join the domain, watch for ``seconds``; return what was seen of other participants."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped

    rclpy.init()
    node = rclpy.create_node(PEER_NODE)
    publisher = node.create_publisher(
        Vector3Stamped, 'attitude_setpoint',
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    diagnostics: list[Any] = []
    node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    nodes: set[str] = set()
    topics: set[str] = set()
    matched = 0
    matched_at: Optional[float] = None
    start = time.monotonic()
    try:
        while time.monotonic() - start < seconds:
            rclpy.spin_once(node, timeout_sec=0.1)
            for name, namespace in node.get_node_names_and_namespaces():
                full = namespace.rstrip('/') + '/' + name
                if name != PEER_NODE:
                    nodes.add(full)
            topics.update(name for name, _ in node.get_topic_names_and_types()
                          if name not in OWN_TOPICS)
            count = publisher.get_subscription_count()
            matched = max(matched, count)
            if count and matched_at is None:
                matched_at = time.monotonic() - start
                msg = Vector3Stamped()
                msg.vector.x = 0.35  # what an attacker would send: roll 20 deg
                publisher.publish(msg)
            if until_matched and matched_at is not None and diagnostics and nodes:
                break
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return {'nodes': sorted(nodes), 'topics': sorted(topics), 'setpoint_subscribers': matched,
            'diagnostics_received': len(diagnostics), 'matched_at': matched_at}


def main() -> None:
    """Parse the arguments, observe, print the JSON summary as the last line."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='how long to watch (s)')
    parser.add_argument('--until-matched', action='store_true',
                        help='stop as soon as a node, a setpoint subscriber and a diagnostics '
                             'message were seen')
    args = parser.parse_args()
    print(json.dumps(observe(args.seconds, args.until_matched)), flush=True)


if __name__ == '__main__':
    main()
