"""
Read a raw subscription's bytes: the fast CDR reader first, rclpy's deserializer after it.

The nodes take the control loop's messages raw (see :mod:`quad_msgs_util.ros.cdr_codec`). What the
fast reader does not recognise (XCDR2, another layout) may still be a message rclpy can read;
only what neither can read is malformed.
"""

from __future__ import annotations

from typing import Any, Callable

from quad_msgs_util.ros.cdr_codec import CdrError
from rclpy.serialization import deserialize_message


class MalformedMessage(ValueError):
    """Bytes that are no message of the subscription's type; the text says why, on one line."""


def read_raw(data: bytes, decode: Callable[[bytes], Any], msg_type: type) -> Any:
    """Return ``decode(data)``, else the rclpy message; raise MalformedMessage for neither."""
    try:
        return decode(data)
    except CdrError:
        pass
    try:
        return deserialize_message(data, msg_type)
    except Exception as error:  # noqa: B902 - the deserializer raises many types
        raise MalformedMessage(f'undecodable {msg_type.__name__} of {len(data)} bytes '
                               f'({" ".join(str(error).split())})') from None
