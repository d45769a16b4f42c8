"""Which discovered topics a recorder subscribes to (pure Python, no rclpy)."""

from __future__ import annotations

from typing import Iterable, Sequence


def resolve_name(topic: str, namespace: str = '/') -> str:
    """Resolve a relative topic name against ``namespace`` (``~`` is not supported)."""
    if topic.startswith('/'):
        return topic
    ns = namespace.rstrip('/')
    return f'{ns}/{topic}'


def is_hidden(topic: str) -> bool:
    """Tell whether a topic is hidden (a name token starts with ``_``)."""
    return any(tok.startswith('_') for tok in topic.split('/') if tok)


def select_topics(
    graph: Iterable[tuple[str, Sequence[str]]],
    wanted: set[str] | None,
    subscribed: set[str],
    include_hidden: bool = False,
) -> tuple[list[tuple[str, str]], list[str]]:
    """
    Pick new topics to subscribe from ``(name, types)`` pairs of the ROS graph.

    ``wanted`` is the set of absolute names to record, or None for all (hidden ones only with
    ``include_hidden``). Returns ``([(name, type), ...], warnings)``; topics with more than one
    type are skipped with a warning.
    """
    new: list[tuple[str, str]] = []
    warnings: list[str] = []
    for name, types in graph:
        if name in subscribed:
            continue
        if wanted is not None:
            if name not in wanted:
                continue
        elif is_hidden(name) and not include_hidden:
            continue
        if len(types) != 1:
            warnings.append(f'topic {name} has several types {list(types)}; not recorded')
            continue
        new.append((name, types[0]))
    return new, warnings
