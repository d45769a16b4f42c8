"""quad_plant.robot_description: the URDF parses, its five links where the physics has them."""

from __future__ import annotations

from dataclasses import replace
import xml.etree.ElementTree as ET

import pytest
from quad_msgs_util.interface import ROTOR_NAMES
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.robot_description import urdf
from quad_plant.vehicle_frames import VehicleFrames


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle(default_vehicle_file())


def numbers(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def test_links_and_joints(vehicle):
    root = ET.fromstring(urdf(vehicle, VehicleFrames.named('v0/')))
    assert root.tag == 'robot' and root.get('name') == vehicle.name
    links = [link.get('name') for link in root.findall('link')]
    assert links == ['v0/base_link'] + [f'v0/{name}' for name in ROTOR_NAMES]
    joints = root.findall('joint')
    assert len(joints) == 4
    arm = vehicle.arm_length
    # The "+" layout in the mixer's order (docs/PHYSICS.md): front, right, rear, left.
    expected = [(arm, 0.0, 0.0), (0.0, -arm, 0.0), (-arm, 0.0, 0.0), (0.0, arm, 0.0)]
    spins = [1.0, -1.0, 1.0, -1.0]  # rotors 1, 3 counter-clockwise seen from above
    for joint, name, position, spin in zip(joints, ROTOR_NAMES, expected, spins):
        assert joint.get('name') == f'v0/{name}_joint'
        assert joint.get('type') == 'continuous'
        assert joint.find('parent').get('link') == 'v0/base_link'
        assert joint.find('child').get('link') == f'v0/{name}'
        assert numbers(joint.find('origin').get('xyz')) == pytest.approx(position, abs=1e-15)
        assert numbers(joint.find('axis').get('xyz')) == [0.0, 0.0, spin]


def test_body_inertia_and_rotor_size(vehicle):
    root = ET.fromstring(urdf(vehicle, VehicleFrames.named()))
    body = root.find("link[@name='base_link']")
    inertial = body.find('inertial')
    assert float(inertial.find('mass').get('value')) == vehicle.mass
    inertia = inertial.find('inertia')
    assert [float(inertia.get(k)) for k in ('ixx', 'iyy', 'izz')] == [
        vehicle.inertia_xx, vehicle.inertia_yy, vehicle.inertia_zz]
    disc = root.find("link[@name='rotor_1']/visual[@name='disc']/geometry/cylinder")
    assert float(disc.get('radius')) == vehicle.rotor.radius
    # Every material a visual names is defined once at the top.
    defined = {m.get('name') for m in root.findall('material')}
    used = {m.get('name') for m in root.iter('material') if m.find('color') is None}
    assert used and used <= defined


def test_any_name_is_escaped(vehicle):
    odd = replace(vehicle, name='a<b & "c"')
    root = ET.fromstring(urdf(odd, VehicleFrames.named()))
    assert root.get('name') == 'a<b & "c"'
