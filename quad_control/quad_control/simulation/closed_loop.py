"""
The in-process closed loop: plant, controller and reference in one Python process.

It performs, step for step, what the plant and controller nodes do over DDS in
lockstep: snapshot, IMU quaternion to attitude state, controller update, hold
the voltages for one control period.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

from quad_control.attitude_controller import AttitudeController, ControlOutput
from quad_control.measured_state import state_from_imu
from quad_control.reference import AttitudeReference, ReferenceGenerator
from quad_plant.simulation import PlantState, Simulation


@dataclass
class ClosedLoopLog:
    """Samples of one closed-loop run, one per control step."""

    plant: list[PlantState] = field(default_factory=list)
    references: list[AttitudeReference] = field(default_factory=list)
    outputs: list[ControlOutput] = field(default_factory=list)


def run_closed_loop(simulation: Simulation, controller: AttitudeController,
                    references: ReferenceGenerator, duration: float, control_period: float,
                    on_step: Optional[Callable[[int, int], None]] = None) -> ClosedLoopLog:
    """Run for ``duration`` seconds of simulated time and log every control step."""
    steps_per_control = simulation.steps_for(control_period)
    count = round(duration / control_period)
    log = ClosedLoopLog()
    for index in range(count):
        snapshot = simulation.snapshot()
        state = state_from_imu(snapshot.time_ns, snapshot.orientation,
                               snapshot.angular_velocity)
        reference = references.sample(state.time)
        output = controller.update(state, reference)
        log.plant.append(snapshot)
        log.references.append(reference)
        log.outputs.append(output)
        simulation.advance_steps(output.voltages, steps_per_control)
        if on_step is not None:
            on_step(index + 1, count)
    return log
