"""
The one place the bag writer depends on rosbags beyond its readers and plain data classes.

rosbags (0.11.9, pinned) stays for the message types: it holds the Jazzy message definitions
without a ROS installation. The bag files themselves are written with Foxglove's ``mcap``
library and Python's ``sqlite3`` (see :mod:`quad_msgs_util.bag.bag_writer` for why), so all we
take from rosbags is, per message type, the ``ros2msg`` text and the RIHS01 type hash that
rosbag2 stores with every topic. :func:`message_definition` is that use; it goes through
``Typestore.fielddefs``, ``Typestore.generate_msgdef`` and ``Typestore.hash_rihs01``, which
rosbags documents loosely. ``quad_msgs_util/test/test_rosbags_compat.py`` fails naming the
attribute
if an upgrade changes any of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: What :func:`message_definition` uses of a rosbags Typestore (checked by the test).
TYPESTORE_ATTRIBUTES = ('fielddefs', 'generate_msgdef', 'hash_rihs01')


@dataclass(frozen=True)
class MessageDefinition:
    """A message type as rosbag2 stores it: schema text, its encoding and the type hash."""

    msgtype: str
    encoding: str
    text: str
    rihs01: str


def message_definition(typestore: Any, msgtype: str) -> MessageDefinition | None:
    """
    Return the ``ros2msg`` definition (with its dependencies) and RIHS01 hash of ``msgtype``.

    ``msgtype`` is ``pkg/msg/Name``; None when the typestore does not know it. The text is
    the concatenated form rosbag2 writes into MCAP schemas and the sqlite3
    ``message_definitions`` table (``====...`` and ``MSG: pkg/msg/Dep`` between types).
    """
    if msgtype not in typestore.fielddefs:
        return None
    text, _md5 = typestore.generate_msgdef(msgtype, ros_version=2)
    return MessageDefinition(msgtype, 'ros2msg', text, typestore.hash_rihs01(msgtype))
