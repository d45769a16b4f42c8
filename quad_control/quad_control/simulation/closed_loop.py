"""
The in-process closed loop: plant, controller and reference in one Python process.

It performs, step for step, what the plant and controller nodes do over DDS in
lockstep: snapshot, IMU quaternion to attitude state, controller update, hold
the voltages for one control period.

With the realism IMU (noise, estimated orientation, transport delay: quad_plant.realism) it
follows the plant node's lockstep rule for it (docs/REALISM.md): the controller answers each
measured state as it leaves the delay line, stamped with its measurement time; the plant holds
the hover voltages until the first one is out, and then each answer until the next.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

from quad_control.attitude_controller import AttitudeController, ControlOutput
from quad_control.input_guard import InputGuard
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference, ReferenceGenerator
from quad_msgs_util.interface import ROTOR_NAMES
from quad_plant.realism.battery import BatteryStateFields
from quad_plant.simulation import PlantState, Simulation
from quad_plant.supervisor import PlantSupervisor, SupervisorSettings


class InProcessSupervision:
    """
    The nodes' supervision, unchanged, between the in-process plant and controller.

    Each state goes through the controller's :class:`InputGuard` (as the node's imu callback
    does) and each command through the plant's :class:`PlantSupervisor` in lockstep (as the
    plant node's command callback does), so an in-process run applies exactly the checks and
    the clamping a lockstep DDS run applies. Anything they refuse would stall a lockstep run
    (the plant waits for a valid answer): here it is a RuntimeError naming the reason.
    """

    def __init__(self, simulation: Simulation) -> None:
        motor = simulation.vehicle.motor
        self.guard = InputGuard()
        self.supervisor = PlantSupervisor('lockstep', ROTOR_NAMES, motor.voltage_min,
                                          motor.voltage_max, simulation.hover_voltage,
                                          SupervisorSettings(), 0.0)
        self.supervisor.start(0.0)

    def state(self, snapshot: PlantState) -> AttitudeState:
        """Validate a published state as the controller's imu callback does; await its answer."""
        self.supervisor.state_published(snapshot.time, snapshot.time_ns)
        decision = self.guard.imu(snapshot.time_ns, tuple(snapshot.orientation),
                                  tuple(snapshot.angular_velocity), 0, snapshot.time)
        if not decision.accepted:
            raise RuntimeError(f'in-process run: the controller refused a state: '
                               f'{decision.rejection}')
        return decision.value

    def voltages(self, stamp_ns: int, voltages: tuple, time: float) -> tuple:
        """Return the voltages the plant applies to the answer to the state ``stamp_ns``."""
        decision = self.supervisor.on_command(time, stamp_ns, stamp_ns, ROTOR_NAMES, voltages,
                                              time)
        if not decision.step:
            raise RuntimeError(f'in-process run: the plant did not step on the answer '
                               f'({decision.outcome}: {self.supervisor.last_error})')
        return decision.voltages


@dataclass
class ClosedLoopLog:
    """Samples of one closed-loop run, one per control step."""

    plant: list[PlantState] = field(default_factory=list)
    references: list[AttitudeReference] = field(default_factory=list)
    outputs: list[ControlOutput] = field(default_factory=list)
    #: Diagonal variances (orientation, angular velocity, acceleration) of the imu messages.
    imu_variances: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: The realism battery's states as the plant node publishes them: (stamp [ns], values).
    battery: list[tuple[int, BatteryStateFields]] = field(default_factory=list)
    #: At each fault start or end: (stamp [ns], the realism /diagnostics values, active faults).
    fault_reports: list[tuple[int, dict[str, str], list[str]]] = field(default_factory=list)


def run_closed_loop(simulation: Simulation, controller: AttitudeController,
                    references: ReferenceGenerator, duration: float, control_period: float,
                    on_step: Optional[Callable[[int, int], None]] = None) -> ClosedLoopLog:
    """Run for ``duration`` seconds of simulated time and log every control step."""
    if simulation.sensor_delay_line:
        return _run_measured(simulation, controller, references, duration, on_step)
    steps_per_control = simulation.steps_for(control_period)
    count = round(duration / control_period)
    log = ClosedLoopLog()
    supervision = InProcessSupervision(simulation)
    for index in range(count):
        snapshot = simulation.snapshot()
        state = supervision.state(snapshot)
        reference = references.sample(state.time)
        output = controller.update(state, reference)
        log.plant.append(snapshot)
        log.references.append(reference)
        log.outputs.append(output)
        simulation.advance_steps(supervision.voltages(snapshot.time_ns, output.voltages,
                                                      snapshot.time), steps_per_control)
        if simulation.realism is not None:
            _note_realism(simulation, log)
        if on_step is not None:
            on_step(index + 1, count)
    return log


def _run_measured(simulation: Simulation, controller: AttitudeController,
                  references: ReferenceGenerator, duration: float,
                  on_step: Optional[Callable[[int, int], None]]) -> ClosedLoopLog:
    """
    :func:`run_closed_loop` with the realism IMU: what the lockstep plant node does with it.

    The plant steps to the next release of a measured state, the controller answers it (its
    stamp is the measurement time), and the plant holds the answer until the next release,
    up to ``duration`` of simulated time (as the node's ``max_sim_time``).
    """
    end = simulation.steps_for(duration)
    period = simulation.realism.imu.period_steps  # type: ignore[union-attr]
    total = max(1, -(-end // period))
    log = ClosedLoopLog(imu_variances=simulation.realism.imu_variances)  # type: ignore
    supervision = InProcessSupervision(simulation)
    states = simulation.take_due_states()
    if not states:  # the first sample is still in the delay line: hold the hover voltages
        simulation.advance_steps((simulation.hover_voltage,) * 4,
                                 simulation.steps_to_next_state())
        _note_realism(simulation, log)
        states = simulation.take_due_states()
    index = 0
    while simulation.steps < end:
        snapshot = states[-1]
        state = supervision.state(snapshot)
        reference = references.sample(state.time)
        output = controller.update(state, reference)
        log.plant.extend(states)
        log.references.extend([reference] * len(states))
        log.outputs.extend([output] * len(states))
        simulation.advance_steps(supervision.voltages(snapshot.time_ns, output.voltages,
                                                      snapshot.time),
                                 simulation.steps_to_next_state())
        _note_realism(simulation, log)
        states = simulation.take_due_states()
        index += 1
        if on_step is not None:
            on_step(min(index, total), total)
    return log


def _note_realism(simulation: Simulation, log: ClosedLoopLog) -> None:
    """
    Log what the plant node reports after this advance.

    The battery state when one is due, and at a fault's start or end the realism part of its
    /diagnostics.
    """
    realism = simulation.realism
    assert realism is not None
    fields = realism.battery_due(simulation.time_ns)
    if fields is not None:
        log.battery.append((simulation.time_ns, fields))
    if realism.take_fault_events(simulation.steps):
        log.fault_reports.append((simulation.time_ns, realism.status(simulation.steps),
                                  realism.active_faults(simulation.steps)))
