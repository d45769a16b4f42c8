"""
In-process runs use the nodes' supervision unchanged (issue 11, section 1).

quad_control.simulation.closed_loop passes every state through the controller's InputGuard and
every command through the plant's PlantSupervisor in lockstep, as the two nodes do over DDS:
an out-of-range command is clamped exactly as the plant node clamps it, and a command the
plant node would refuse (a lockstep run would stall on it) stops the run with its reason.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from quad_control.reference import ReferenceGenerator
from quad_control.simulation.closed_loop import InProcessSupervision, run_closed_loop
from quad_msgs_util.vehicle_parameters import default_vehicle_file, load_vehicle
from quad_plant.simulation import Simulation

VEHICLE = load_vehicle(default_vehicle_file())


class FixedOutput:
    """A controller that always answers the same voltages."""

    def __init__(self, voltages: tuple) -> None:
        self.voltages = voltages
        self.states = []

    def update(self, state, reference):  # noqa: ANN001, ANN201 - AttitudeController's call
        self.states.append(state)
        return SimpleNamespace(voltages=self.voltages)


def test_commands_beyond_the_motor_range_are_clamped_as_the_plant_node_clamps_them():
    motor = VEHICLE.motor
    simulation = Simulation(VEHICLE, 'attitude', 0.001)
    controller = FixedOutput((100.0, -5.0, motor.voltage_max, 0.5 * motor.voltage_max))
    log = run_closed_loop(simulation, controller, ReferenceGenerator(), 0.01, 0.002)
    assert len(log.plant) == 5 and len(controller.states) == 5
    applied = log.plant[-1].voltages
    assert applied == pytest.approx((motor.voltage_max, motor.voltage_min, motor.voltage_max,
                                     0.5 * motor.voltage_max))


def test_a_command_the_plant_node_refuses_stops_the_run_with_its_reason():
    simulation = Simulation(VEHICLE, 'attitude', 0.001)
    controller = FixedOutput((math.nan, 1.0, 1.0, 1.0))
    with pytest.raises(RuntimeError, match='did not step on the answer'):
        run_closed_loop(simulation, controller, ReferenceGenerator(), 0.01, 0.002)


def test_the_guard_and_the_supervisor_count_what_they_saw():
    simulation = Simulation(VEHICLE, 'attitude', 0.001)
    supervision = InProcessSupervision(simulation)
    snapshot = simulation.snapshot()
    state = supervision.state(snapshot)
    assert state.time == snapshot.time and supervision.supervisor.awaiting_ns == snapshot.time_ns
    assert supervision.voltages(snapshot.time_ns, (99.0,) * 4, snapshot.time) == \
        (VEHICLE.motor.voltage_max,) * 4
    assert supervision.supervisor.clamped_commands == 1
    assert supervision.supervisor.commands_received == 1
    # An answer to a state that is not awaited (stale stamp) is what a lockstep plant ignores.
    with pytest.raises(RuntimeError, match='stale'):
        supervision.voltages(snapshot.time_ns, (1.0,) * 4, snapshot.time)
