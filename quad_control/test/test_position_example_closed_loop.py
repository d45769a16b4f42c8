"""
The position-controller example on the real plant and controller, in one process, no ROS.

The same chain as over DDS (tests/integration/test_position_example.py), call for call: the
free-flight plant (quad_plant.simulation, 1 ms RK4) gives a state at 250 Hz, the odom the node
would read (pose in the world, twist in the body frame) goes through the example's
``world_velocity``, ``WaypointSequencer`` and ``PositionLaw`` at 50 Hz, the attitude quaternion
and the thrust go through the controller's InputGuard (as controller_node decodes them) into
its ReferenceGenerator, and AttitudeController answers every state. Deterministic: the numbers
the DDS run is measured against. pid flies the three waypoints in 11.1 s (bound 12 s), arrival
errors 8.1, 24.6 and 22.1 mm (bound: the 0.05 m radius); geometric in 13.2 s (bound 15 s).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from quad_control.attitude_controller import AttitudeController
from quad_control.examples.position_law import (PositionLaw, VehicleLimits, waypoints_from_flat,
                                                WaypointSequencer, world_velocity)
from quad_control.input_guard import GuardSettings, InputGuard
from quad_control.measured_state import state_from_imu
from quad_control.reference import ReferenceGenerator
from quad_msgs_util.attitude_math import rotation_matrix_from_quaternion
from quad_msgs_util.vehicle_parameters import load_vehicle
from quad_plant.simulation import Simulation

OS4 = Path(__file__).resolve().parents[2] / 'quad_msgs_util' / 'config' / 'os4.yaml'
WAYPOINTS = [1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.5, 0.5, 0.0, 0.0, 1.0, 0.0]
CONTROL_STEPS = 4  # physics steps of 1 ms per state: 250 Hz, as the DDS test's plant
OUTER_EVERY = 5  # states per outer-loop update: 50 Hz


def fly(law: str, max_time: float = 30.0) -> tuple[WaypointSequencer, float]:
    """Fly the three waypoints under ``law``; return the sequencer and the time at the end."""
    vehicle = load_vehicle(str(OS4))
    simulation = Simulation(vehicle, 'free_flight', 0.001)
    controller = AttitudeController(vehicle, law)
    guard = InputGuard(GuardSettings(max_thrust=controller.max_thrust))
    references = ReferenceGenerator()
    law_ = PositionLaw(VehicleLimits.from_vehicle(vehicle.mass, vehicle.gravity,
                                                  controller.max_thrust))
    sequencer = WaypointSequencer(waypoints_from_flat(WAYPOINTS), 0.05, 0.1, 0.5)
    last = None
    for count in range(round(max_time * 1000 / CONTROL_STEPS)):
        plant = simulation.snapshot()
        if count % OUTER_EVERY == 0:
            rotation = rotation_matrix_from_quaternion(*plant.orientation)
            body = [sum(rotation[row][col] * plant.velocity[row] for row in range(3))
                    for col in range(3)]  # the odom's twist (body frame, REP-105)
            velocity = world_velocity(plant.orientation, body)
            sequencer.update(plant.time, plant.position, velocity)
            if sequencer.finished:
                return sequencer, plant.time
            target = sequencer.target
            command = law_.update(plant.position, velocity, target.position, target.yaw,
                                  0.0 if last is None else plant.time - last, plant.orientation)
            last = plant.time
            references.set_setpoint(*guard.quaternion_setpoint(command.orientation).value)
            references.set_thrust(guard.thrust_setpoint((0.0, 0.0, command.thrust),
                                                        (0.0, 0.0, 0.0)).value, plant.time)
        state = state_from_imu(plant.time_ns, plant.orientation, plant.angular_velocity)
        output = controller.update(state, references.sample(state.time))
        simulation.advance_steps(output.voltages, CONTROL_STEPS)
    return sequencer, simulation.time


@pytest.mark.parametrize('law, flight_time', [('pid', 12.0), ('geometric', 15.0)])
def test_the_example_flies_three_waypoints_on_the_real_plant_and_controller(law, flight_time):
    sequencer, end = fly(law)
    arrivals = sequencer.arrivals
    print(f'{law}: ' + ', '.join(f'{a.time:.3f} s {a.error * 1e3:.1f} mm' for a in arrivals))
    assert sequencer.finished, f'{law}: {len(arrivals)} arrivals by {end:.1f} s'
    assert [a.index for a in arrivals] == [0, 1, 2]
    assert all(a.error <= a.max_error <= 0.05 for a in arrivals)
    assert end <= flight_time, end
