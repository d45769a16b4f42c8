"""
Examples of stacks built on the attitude controller: not part of it, only users of its topics.

``position_controller_node`` (executable ``example_position_controller``) flies the free-flight
vehicle through waypoints by sending attitude quaternion and collective thrust setpoints, as a
flight stack's outer loop would; ``position_law`` is its pure core.
"""
