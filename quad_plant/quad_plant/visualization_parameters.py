"""
The plant node's TF and visualisation parameters, and the options they give (no ROS here).

:data:`VISUALIZATION_PARAMETERS` is appended to the plant's table
(:data:`quad_plant.plant_parameters.PLANT_PARAMETERS`), so they are declared, checked and
documented like every other plant parameter; :class:`VisualizationOptions` is what
:class:`quad_plant.plant_visualization.PlantVisualization` takes. Kept apart from the ROS side
so that the pure parameter table can import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from quad_msgs_util.parameter_table import ParameterSpec
from quad_plant.vehicle_frames import AUTO_PREFIX

#: Appended to the plant's table (quad_plant.plant_parameters.PLANT_PARAMETERS).
VISUALIZATION_PARAMETERS = (
    ParameterSpec('frame_prefix', AUTO_PREFIX, 'prefix of every TF frame and URDF link and '
                  'joint: auto = the node namespace + / (none in the root namespace), empty = '
                  'none, else this text (+ / if it has none)', read_only=True),
    ParameterSpec('publish_tf', True, '/tf and /tf_static (needs tf2_msgs, a full ROS 2 '
                  'install; without it one INFO line says TF is off)', read_only=True),
    ParameterSpec('rotor_tf', True, 'also base_link -> rotor_N on /tf; false when '
                  'robot_state_publisher makes them from joint_states', read_only=True),
    ParameterSpec('publish_markers', True, 'thrust arrows and the reference attitude on '
                  'markers (MarkerArray) while subscribed', read_only=True),
    ParameterSpec('marker_rate', 20.0, 'markers: at most this many per wall second [Hz]', True,
                  0.5, 100.0, unit='Hz'),
)


@dataclass(frozen=True)
class VisualizationOptions:
    """How much to publish, and the unprefixed names of the world and body frames."""

    world_frame: str = 'odom'
    body_frame: str = 'base_link'
    publish_tf: bool = True
    rotor_tf: bool = True
    publish_markers: bool = True
    marker_rate: float = 20.0

    @classmethod
    def from_parameters(cls, get: Callable[[str], Any]) -> 'VisualizationOptions':
        """Read the options from the node's (already checked) parameters."""
        return cls(world_frame=get('world_frame_id').value, body_frame=get('frame_id').value,
                   publish_tf=get('publish_tf').value, rotor_tf=get('rotor_tf').value,
                   publish_markers=get('publish_markers').value,
                   marker_rate=get('marker_rate').value)
