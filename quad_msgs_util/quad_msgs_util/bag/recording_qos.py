"""
QoS a recorder offers to publishers and records in the bag (pure Python, no rclpy).

The rules follow rosbag2's recorder (``adapt_request_to_offers``): subscribe reliable only if
every publisher offers reliable, else best-effort (a best-effort publisher never reaches a
reliable subscriber); transient-local only if every publisher offers it, else volatile.
The policy values are the rmw enum values, which rclpy and rosbags share.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

_NS = 1_000_000_000
# rmw's RMW_DURATION_INFINITE (also what rclpy reports for "no deadline")
INFINITE_NS = 9223372036854775807


@dataclass(frozen=True)
class SubscriptionQos:
    """Policies a recorder subscription uses."""

    reliability: str
    durability: str
    depth: int


def qos_time(ns: int) -> QosTime:
    """Convert a duration in ns to the sec/nsec pair the bag stores."""
    ns = max(0, int(ns))
    return QosTime(ns // _NS, ns % _NS)


def qos_from_policies(
    history: int,
    depth: int,
    reliability: int,
    durability: int,
    deadline_ns: int = INFINITE_NS,
    lifespan_ns: int = INFINITE_NS,
    liveliness: int = 1,
    liveliness_lease_ns: int = INFINITE_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> Qos:
    """Build a rosbags Qos from rmw policy values (as in rclpy's QoSProfile)."""
    def enum(cls: type, value: int, unknown: object) -> object:
        try:
            return cls(int(value))
        except ValueError:
            return unknown
    return Qos(
        enum(QosHistory, history, QosHistory.UNKNOWN),
        int(depth),
        enum(QosReliability, reliability, QosReliability.UNKNOWN),
        enum(QosDurability, durability, QosDurability.UNKNOWN),
        qos_time(deadline_ns),
        qos_time(lifespan_ns),
        enum(QosLiveliness, liveliness, QosLiveliness.UNKNOWN),
        qos_time(liveliness_lease_ns),
        bool(avoid_ros_namespace_conventions),
    )


def subscription_qos_for(offers: Sequence[Qos], depth: int = 1000) -> SubscriptionQos:
    """Return the subscription policies matching all offered profiles ``offers``."""
    reliable = bool(offers) and all(q.reliability == QosReliability.RELIABLE for q in offers)
    transient = bool(offers) and all(
        q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    return SubscriptionQos(
        'reliable' if reliable else 'best_effort',
        'transient_local' if transient else 'volatile',
        int(depth),
    )


def is_compatible(sub: SubscriptionQos, offer: Qos) -> bool:
    """Tell whether a publisher offering ``offer`` reaches subscription ``sub``."""
    if sub.reliability == 'reliable' and offer.reliability != QosReliability.RELIABLE:
        return False
    if (sub.durability == 'transient_local'
            and offer.durability != QosDurability.TRANSIENT_LOCAL):
        return False
    return True
