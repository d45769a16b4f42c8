"""The rosbags surface the bag writer relies on: fails naming the attribute if rosbags changes."""

from __future__ import annotations

import inspect

from quad_msgs_util.bag.bag_writer import jazzy_typestore
from quad_msgs_util.bag.rosbags_compat import message_definition, TYPESTORE_ATTRIBUTES


def test_typestore_attributes_exist() -> None:
    store = jazzy_typestore()
    for name in TYPESTORE_ATTRIBUTES:
        assert hasattr(store, name), f'rosbags Typestore has no attribute {name!r} any more'
    assert isinstance(store.fielddefs, dict), 'rosbags Typestore.fielddefs is not a dict'
    params = inspect.signature(store.generate_msgdef).parameters
    assert 'ros_version' in params, 'rosbags Typestore.generate_msgdef lost ros_version'


def test_message_definition_as_rosbag2_stores_it() -> None:
    store = jazzy_typestore()
    simple = message_definition(store, 'std_msgs/msg/UInt32')
    assert simple is not None
    assert simple.encoding == 'ros2msg' and simple.text.strip() == 'uint32 data'
    # the Jazzy RIHS01 hash of std_msgs/msg/UInt32 (as in `ros2 interface` / rosbag2 bags)
    assert simple.rihs01 == (
        'RIHS01_a5c874829b752bc5fa190024b0ad76f578cc278271e855c7d02a818b3516fb4a')
    nested = message_definition(store, 'geometry_msgs/msg/Vector3Stamped')
    assert nested is not None
    # dependencies follow, each after a line of 80 '=' and 'MSG: pkg/Name' as the field
    # names the type (rosbag2's LocalMessageDefinitionSource writes the same)
    assert f'{"=" * 80}\nMSG: std_msgs/Header\n' in nested.text, (
        'rosbags Typestore.generate_msgdef changed its dependency separator')
    assert 'MSG: geometry_msgs/Vector3\n' in nested.text
    assert message_definition(store, 'no_pkg/msg/Nope') is None
