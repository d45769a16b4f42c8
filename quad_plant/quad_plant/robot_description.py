"""
The vehicle as a URDF robot model, built from its parameters (no ROS here).

robot_state_publisher and RViz's RobotModel read this from the ``robot_description`` topic.
Five links: the body ``<prefix>base_link`` (the vehicle's mass and principal inertias, a hub and
the "+" arms, the front arm red so the heading shows) and the four rotors ``<prefix>rotor_N``
(a disc of the rotor radius and one blade of its chord, so the spin shows). Each rotor hangs on
a continuous joint ``<prefix>rotor_N_joint`` at its arm position, its axis the rotor's spin
vector (see :mod:`quad_plant.vehicle_frames`, which places the same frames on /tf).

Names carry the vehicle's frame prefix already, so robot_state_publisher needs no
``frame_prefix`` of its own (leave it empty). The document is built with xml.etree, so
any vehicle name is escaped and the text always parses.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.vehicle_frames import rotor_positions, ROTOR_SPIN, VehicleFrames

HUB = 0.06  # m, edge of the body's central box
ARM_WIDTH = 0.015  # m
ARM_HEIGHT = 0.01  # m
ROTOR_LIFT = 0.02  # m, the discs drawn this far above the arm plane (the physics: in it)
COLOURS = {
    'body': '0.25 0.25 0.3 1',
    'front': '0.85 0.1 0.1 1',
    'disc': '0.6 0.6 0.65 0.35',
    'blade': '0.1 0.1 0.1 1',
}


def _number(value: float) -> str:
    """Return a float the way URDF attributes take it (shortest repr, no exponent surprises)."""
    return repr(float(value))


def _triple(values: tuple[float, float, float]) -> str:
    return ' '.join(_number(v) for v in values)


def _visual(link: ET.Element, name: str, geometry: tuple[str, dict[str, str]],
            xyz: tuple[float, float, float], colour: str) -> None:
    """Append a visual with one geometry, its origin and a named material."""
    visual = ET.SubElement(link, 'visual', name=name)
    ET.SubElement(visual, 'origin', xyz=_triple(xyz), rpy='0 0 0')
    shape = ET.SubElement(visual, 'geometry')
    ET.SubElement(shape, geometry[0], **geometry[1])
    ET.SubElement(visual, 'material', name=colour)


def urdf(vehicle: VehicleParameters, frames: VehicleFrames) -> str:
    """Return the URDF document of ``vehicle`` with the link and joint names of ``frames``."""
    robot = ET.Element('robot', name=vehicle.name)
    for name, rgba in COLOURS.items():
        material = ET.SubElement(robot, 'material', name=name)
        ET.SubElement(material, 'color', rgba=rgba)

    arm = vehicle.arm_length
    body = ET.SubElement(robot, 'link', name=frames.body)
    inertial = ET.SubElement(body, 'inertial')
    ET.SubElement(inertial, 'origin', xyz='0 0 0', rpy='0 0 0')
    ET.SubElement(inertial, 'mass', value=_number(vehicle.mass))
    ET.SubElement(inertial, 'inertia', ixx=_number(vehicle.inertia_xx), ixy='0', ixz='0',
                  iyy=_number(vehicle.inertia_yy), iyz='0', izz=_number(vehicle.inertia_zz))
    _visual(body, 'hub', ('box', {'size': _triple((HUB, HUB, 2 * ARM_HEIGHT))}),
            (0.0, 0.0, 0.0), 'body')
    _visual(body, 'arm_front', ('box', {'size': _triple((arm, ARM_WIDTH, ARM_HEIGHT))}),
            (arm / 2, 0.0, 0.0), 'front')
    _visual(body, 'arm_rear', ('box', {'size': _triple((arm, ARM_WIDTH, ARM_HEIGHT))}),
            (-arm / 2, 0.0, 0.0), 'body')
    _visual(body, 'arms_lateral',
            ('box', {'size': _triple((ARM_WIDTH, 2 * arm, ARM_HEIGHT))}), (0.0, 0.0, 0.0),
            'body')

    radius = vehicle.rotor.radius
    chord = vehicle.rotor.chord
    for i, position in enumerate(rotor_positions(arm)):
        rotor = ET.SubElement(robot, 'link', name=frames.rotors[i])
        _visual(rotor, 'disc', ('cylinder', {'radius': _number(radius), 'length': '0.004'}),
                (0.0, 0.0, ROTOR_LIFT), 'disc')
        _visual(rotor, 'blade', ('box', {'size': _triple((2 * radius, chord, 0.003))}),
                (0.0, 0.0, ROTOR_LIFT), 'blade')
        joint = ET.SubElement(robot, 'joint', name=frames.joints[i], type='continuous')
        ET.SubElement(joint, 'parent', link=frames.body)
        ET.SubElement(joint, 'child', link=frames.rotors[i])
        ET.SubElement(joint, 'origin', xyz=_triple(position), rpy='0 0 0')
        ET.SubElement(joint, 'axis', xyz=_triple((0.0, 0.0, ROTOR_SPIN[i])))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'
