"""
What the plant publishes for TF, the robot model and RViz: the ROS side of vehicle_frames.

The plant node builds one :class:`PlantVisualization` and calls :meth:`~PlantVisualization.publish`
with every state it publishes. Topics (relative ones follow the node's namespace):

* ``/tf``: ``odom -> base_link`` (free flight: position and attitude) or ``stand -> base_link``
  (test stand: the attitude), and ``base_link -> rotor_N`` (the rotor angles, ``rotor_tf``),
  stamped with the state's stamp; while someone subscribes.
* ``/tf_static``: ``odom -> stand`` on the test stand, once, with the first state's stamp
  (transient local, so late joiners get it).
* ``robot_description`` (std_msgs/String, transient local): the URDF of
  :mod:`quad_plant.robot_description`, once at start-up.
* ``joint_states`` (sensor_msgs/JointState): the rotor joints' angles [rad] and speeds [rad/s],
  what robot_state_publisher needs; while subscribed.
* ``pose`` (geometry_msgs/PoseStamped): the vehicle in ``odom`` (on the stand: the attitude at
  the pivot), in both modes; while subscribed.
* ``markers`` (visualization_msgs/MarkerArray): one thrust arrow per rotor (a rotor's hover
  thrust is an arm long) and the controller's reference attitude as a ghost frame (three
  faint axes at the vehicle), at most ``marker_rate`` times a wall second; while subscribed.
  The plant subscribes to ``attitude_reference`` only while someone watches the markers: the
  controller builds that topic only while it has subscribers.

tf2_msgs is not a PyPI wheel, so /tf and /tf_static exist only where it is importable (a full ROS
2 install); elsewhere the node says so in one INFO line. The transforms go through one code
path either way: :meth:`PlantVisualization.publish` fills TransformStamped messages and hands
them to a :class:`TfOutput`, the real topics (:class:`TfTopics`) or the tests' recording
stand-in, so CI checks frames, stamps and values without tf2_msgs.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Optional, Protocol, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, TransformStamped, Vector3Stamped
from quad_msgs_util.interface import ATTITUDE_REFERENCE
from quad_msgs_util.ros.qos_profiles import input_qos, state_qos
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.robot_description import urdf
from quad_plant.vehicle_frames import (reference_axes, RotorAngles, Snapshot, thrust_arrows,
                                       thrust_scale, Transform, VehicleFrames,
                                       VehicleTransforms, world_pose)
from quad_plant.visualization_parameters import (  # noqa: F401 - re-exported for the node
    VISUALIZATION_PARAMETERS, VisualizationOptions)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

NANOSECONDS = 1_000_000_000
TF = '/tf'
TF_STATIC = '/tf_static'
ROBOT_DESCRIPTION = 'robot_description'
JOINT_STATES = 'joint_states'
POSE = 'pose'
MARKERS = 'markers'
#: The QoS tf2's broadcasters use: /tf reliable volatile depth 100, /tf_static latched.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
#: Published once and kept for late joiners (as robot_state_publisher's users expect).
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
ARROW_SHAFT = 0.012  # m, thrust arrows' shaft diameter
ARROW_HEAD = 0.025  # m, their head diameter
THRUST_COLOUR = (0.1, 0.8, 0.2, 0.9)  # rgba
GHOST_COLOURS = ((1.0, 0.3, 0.3, 0.4), (0.3, 1.0, 0.3, 0.4), (0.3, 0.3, 1.0, 0.4))  # x, y, z
GHOST_LENGTH = 1.5  # arms, the reference axes' length


class TfOutput(Protocol):
    """Where the transforms go: the /tf topics, or a stand-in that records them."""

    def subscribers(self) -> int:
        """Return how many subscribe to /tf (none: the dynamic transforms are not built)."""

    def send(self, transforms: Sequence[TransformStamped]) -> None:
        """Publish the transforms of one state on /tf."""

    def send_static(self, transforms: Sequence[TransformStamped]) -> None:
        """Publish every static transform on /tf_static (once)."""


def tf_message_type() -> tuple[Optional[type], str]:
    """Return tf2_msgs' TFMessage, or None and why it cannot be had."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError as error:
        return None, f'tf2_msgs is not importable ({error})'
    return TFMessage, ''


class TfTopics:
    """The real /tf and /tf_static publishers (only where tf2_msgs is importable)."""

    def __init__(self, node: Node, message_type: type) -> None:
        self._type = message_type
        self._tf = node.create_publisher(message_type, TF, TF_QOS)
        self._static = node.create_publisher(message_type, TF_STATIC, LATCHED_QOS)

    def subscribers(self) -> int:
        """Return how many subscribe to /tf."""
        return self._tf.get_subscription_count()

    def send(self, transforms: Sequence[TransformStamped]) -> None:
        """Publish one TFMessage on /tf."""
        self._tf.publish(self._type(transforms=list(transforms)))

    def send_static(self, transforms: Sequence[TransformStamped]) -> None:
        """Publish one TFMessage on /tf_static."""
        self._static.publish(self._type(transforms=list(transforms)))


def time_of(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of integer nanoseconds."""
    return Time(sec=stamp_ns // NANOSECONDS, nanosec=stamp_ns % NANOSECONDS)


class PlantVisualization:
    """
    The TF, robot model, joint state, pose and marker publishers of one plant.

    ``tf_output``: where transforms go; None = the real /tf topics when ``publish_tf`` is set
    and tf2_msgs is importable, else none (one INFO line says why). ``monotonic`` is the wall
    clock that throttles the markers.
    """

    def __init__(self, node: Node, vehicle: VehicleParameters, mode: str, prefix: str,
                 options: VisualizationOptions = VisualizationOptions(),
                 tf_output: Optional[TfOutput] = None,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.frames = VehicleFrames.named(prefix, options.world_frame, options.body_frame)
        self.transforms = VehicleTransforms(self.frames, vehicle.arm_length, mode,
                                            options.rotor_tf)
        self.free_flight = self.transforms.free_flight
        self.rotor_angles = RotorAngles()
        self.options = options
        self._monotonic = monotonic
        logger = node.get_logger()
        if tf_output is None and options.publish_tf:
            message_type, reason = tf_message_type()
            if message_type is not None:
                tf_output = TfTopics(node, message_type)
            else:
                logger.info(f'TF off: {reason}; /tf and /tf_static need it (a full ROS 2 '
                            'install, or tools/build_tf2_msgs.py of the repository); pose, '
                            'joint_states, markers and robot_description are published')
        elif tf_output is None:
            logger.info('TF off: parameter publish_tf is false')
        self.tf_output = tf_output
        self._static_sent = False
        self._last_tf_stamp = -1
        self._tf_messages: dict[str, TransformStamped] = {}

        self.description = urdf(vehicle, self.frames)
        self.description_pub = node.create_publisher(String, ROBOT_DESCRIPTION, LATCHED_QOS)
        self.description_pub.publish(String(data=self.description))
        qos = state_qos()
        self.joint_pub = node.create_publisher(JointState, JOINT_STATES, qos)
        self.joint_state = JointState(name=list(self.frames.joints))
        self.pose_pub = node.create_publisher(PoseStamped, POSE, qos)
        self.pose = PoseStamped()
        self.pose.header.frame_id = self.frames.world
        self.marker_pub = (node.create_publisher(MarkerArray, MARKERS, qos)
                           if options.publish_markers else None)
        self.marker_period = 1.0 / options.marker_rate
        self.next_markers = -float('inf')
        self.scale = thrust_scale(vehicle.arm_length, vehicle.mass, vehicle.gravity)
        self.ghost_length = GHOST_LENGTH * vehicle.arm_length
        self.markers = self._thrust_markers()
        self.ghost = self._ghost_markers()
        self._node = node
        self.reference_sub: Optional[Any] = None
        self.reference: Optional[tuple[float, float, float]] = None

    # -- per state ---------------------------------------------------------------------
    def publish(self, stamp_ns: int, snapshot: Snapshot) -> None:
        """
        Publish what this state changes, stamped ``stamp_ns`` (the state's stamp).

        Cheap when nobody looks: the rotor angles are integrated (a few float operations), the
        static transforms sent once, and every other message built only while subscribed.
        """
        angles = self.rotor_angles.update(snapshot.time_ns, snapshot.rotor_speeds)
        stamp = None
        output = self.tf_output
        if output is not None:
            if not self._static_sent:
                self._static_sent = True
                static = self.transforms.static(stamp_ns)
                if static:
                    stamp = time_of(stamp_ns)
                    output.send_static(self._messages(static, stamp))
            # A state re-published with its stamp (the lockstep watchdog) is not sent again:
            # tf2 listeners warn TF_REPEATED_DATA about a transform whose stamp they have.
            if stamp_ns > self._last_tf_stamp and output.subscribers():
                self._last_tf_stamp = stamp_ns
                stamp = stamp or time_of(stamp_ns)
                output.send(self._messages(self.transforms.dynamic(stamp_ns, snapshot, angles),
                                           stamp))
        if self.pose_pub.get_subscription_count():
            stamp = stamp or time_of(stamp_ns)
            self._publish_pose(stamp, snapshot)
        if self.joint_pub.get_subscription_count():
            stamp = stamp or time_of(stamp_ns)
            message = self.joint_state
            message.header.stamp = stamp
            message.position = list(angles)
            message.velocity = list(snapshot.rotor_speeds)
            self.joint_pub.publish(message)
        if self.marker_pub is not None:
            now = self._monotonic()
            if now >= self.next_markers:  # subscribers counted at the marker rate only
                self.next_markers = now + self.marker_period
                watched = self.marker_pub.get_subscription_count() > 0
                self._follow_reference(watched)
                if watched:
                    self.marker_pub.publish(self._update_markers(stamp or time_of(stamp_ns),
                                                                 snapshot))

    def _messages(self, transforms: Sequence[Transform],
                  stamp: Time) -> list[TransformStamped]:
        """Return the transforms as TransformStamped (one kept per child frame, refilled)."""
        messages = []
        for transform in transforms:
            message = self._tf_messages.get(transform.child)
            if message is None:
                message = TransformStamped(child_frame_id=transform.child)
                message.header.frame_id = transform.parent
                self._tf_messages[transform.child] = message
            message.header.stamp = stamp
            t = message.transform.translation
            t.x, t.y, t.z = transform.translation
            r = message.transform.rotation
            r.x, r.y, r.z, r.w = transform.rotation
            messages.append(message)
        return messages

    def _publish_pose(self, stamp: Time, snapshot: Snapshot) -> None:
        """Publish the vehicle's pose in the world frame (on the stand: attitude at the pivot)."""
        position, orientation = world_pose(snapshot, self.free_flight)
        pose = self.pose
        pose.header.stamp = stamp
        p = pose.pose.position
        p.x, p.y, p.z = position
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = orientation
        self.pose_pub.publish(pose)

    # -- markers -----------------------------------------------------------------------
    def _thrust_markers(self) -> MarkerArray:
        """Build the marker array once; each update only moves the arrows."""
        array = MarkerArray()
        red, green, blue, alpha = THRUST_COLOUR
        for i in range(4):
            marker = Marker(ns='thrust', id=i, type=Marker.ARROW, action=Marker.ADD)
            marker.header.frame_id = self.frames.world
            marker.scale.x, marker.scale.y = ARROW_SHAFT, ARROW_HEAD
            marker.color.r, marker.color.g, marker.color.b, marker.color.a = (red, green, blue,
                                                                              alpha)
            marker.pose.orientation.w = 1.0
            marker.points = [Point(), Point()]
            array.markers.append(marker)
        return array

    def _update_markers(self, stamp: Time, snapshot: Snapshot) -> MarkerArray:
        """Move the thrust arrows to this state (world frame, so no TF is needed to draw)."""
        arrows = thrust_arrows(snapshot, self.transforms.positions, self.scale,
                               self.free_flight)
        for marker, arrow in zip(self.markers.markers, arrows):
            marker.header.stamp = stamp
            start, end = marker.points
            start.x, start.y, start.z = arrow.start
            end.x, end.y, end.z = arrow.end
        if self.reference is None:
            return self.markers
        origin, _ = world_pose(snapshot, self.free_flight)
        axes = reference_axes(origin, *self.reference, self.ghost_length)
        for marker, (tail, head) in zip(self.ghost, axes):
            marker.header.stamp = stamp
            start, end = marker.points
            start.x, start.y, start.z = tail
            end.x, end.y, end.z = head
        return MarkerArray(markers=self.markers.markers + self.ghost)

    def _ghost_markers(self) -> list[Marker]:
        """Build the reference attitude's three axes (faint red, green, blue arrows)."""
        markers = []
        for axis, (red, green, blue, alpha) in enumerate(GHOST_COLOURS):
            marker = Marker(ns='reference', id=axis, type=Marker.ARROW, action=Marker.ADD)
            marker.header.frame_id = self.frames.world
            marker.scale.x, marker.scale.y = ARROW_SHAFT, ARROW_HEAD
            marker.color.r, marker.color.g, marker.color.b, marker.color.a = (red, green, blue,
                                                                              alpha)
            marker.pose.orientation.w = 1.0
            marker.points = [Point(), Point()]
            markers.append(marker)
        return markers

    def _follow_reference(self, watched: bool) -> None:
        """Subscribe to attitude_reference while the markers are watched, and only then."""
        if watched and self.reference_sub is None:
            self.reference_sub = self._node.create_subscription(
                Vector3Stamped, ATTITUDE_REFERENCE, self._on_reference, input_qos())
        elif not watched and self.reference_sub is not None:
            self._node.destroy_subscription(self.reference_sub)
            self.reference_sub = None
            self.reference = None

    def _on_reference(self, message: Vector3Stamped) -> None:
        """Keep the latest reference attitude (roll, pitch, yaw [rad]); ignore a non-finite one."""
        v = message.vector
        values = (v.x, v.y, v.z)
        if all(math.isfinite(value) for value in values):
            self.reference = values
