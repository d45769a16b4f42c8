"""
The plant's simulation loop: one object shared by the in-process runner and the node.

The plant node and the in-process closed loop both call :meth:`Simulation.advance`
with the same voltages and durations, so a lockstep run over DDS reproduces an
in-process run exactly.

The attitude is integrated as a unit quaternion by default (``attitude_model``
'quaternion'), so any initial attitude is allowed and the vehicle can fly through
pitch +-90 degrees; the Euler angles are outputs. 'euler' integrates ZYX Euler
angles as the first releases did (singular at pitch +-90 degrees, initial pitch
limited to +-89 degrees); both agree with a DOP853 reference to 1e-11 rad
(quad_plant/test/test_dynamics.py).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from quad_msgs_util.attitude_math import (euler_from_quaternion, normalized_quaternion,
                                          quaternion_from_euler, rotation_matrix,
                                          rotation_matrix_from_quaternion)
from quad_msgs_util.propeller_model import rotor_factors
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.disturbance import DisturbanceSchedule
from quad_plant.dynamics import ATTITUDE_MODELS, LAYOUTS, make_derivative
from quad_plant.integrator import rk4_step

MODES = ('attitude', 'free_flight')


@dataclass(frozen=True)
class PlantState:
    """What the plant exposes at one instant: what the IMU and encoders would measure."""

    time: float
    time_ns: int
    roll: float
    pitch: float
    yaw: float
    orientation: tuple[float, float, float, float]
    angular_velocity: tuple[float, float, float]
    specific_force: tuple[float, float, float]
    rotor_speeds: tuple[float, float, float, float]
    voltages: tuple[float, float, float, float]
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    thrust_coefficient: float
    drag_coefficient: float


class StepClock:
    """
    The clock of a plant advanced by fixed physics steps (scalar and batched alike).

    A subclass sets ``physics_step`` [s] and counts ``steps``; the time is computed from the
    count, so it never drifts and both plants stamp the very same times.
    """

    physics_step: float
    steps: int

    @property
    def time(self) -> float:
        """Return the simulated time [s], counted in whole physics steps so it never drifts."""
        return self.steps * self.physics_step

    @property
    def time_ns(self) -> int:
        """Return the simulated time in integer nanoseconds: the stamp of the plant's messages."""
        return round(self.steps * self.physics_step * 1e9)

    def steps_for(self, duration: float) -> int:
        """Return the number of physics steps in ``duration``; it must be a whole multiple."""
        count = round(duration / self.physics_step)
        if count < 1 or abs(count * self.physics_step - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(f'duration = {duration}: must be a positive multiple of the '
                             f'physics step {self.physics_step}')
        return count


class Simulation(StepClock):
    """Quadrotor plant advanced by fixed RK4 steps with a zero-order hold on voltages."""

    def __init__(self, vehicle: VehicleParameters, mode: str = 'attitude',
                 physics_step: float = 1e-3,
                 initial_attitude: Sequence[float] = (0.0, 0.0, 0.0),
                 initial_rates: Sequence[float] = (0.0, 0.0, 0.0),
                 initial_position: Sequence[float] = (0.0, 0.0, 0.0),
                 attitude_model: str = 'quaternion') -> None:
        if mode not in MODES:
            raise ValueError(f'mode = {mode!r}: must be one of {", ".join(MODES)}')
        if attitude_model not in ATTITUDE_MODELS:
            raise ValueError(f'attitude_model = {attitude_model!r}: must be one of '
                             f'{", ".join(ATTITUDE_MODELS)}')
        if not (math.isfinite(physics_step) and 0.0 < physics_step <= 0.01):
            raise ValueError(f'physics_step = {physics_step}: must be in (0, 0.01] s')
        for name, values in (('initial_attitude', initial_attitude),
                             ('initial_rates', initial_rates),
                             ('initial_position', initial_position)):
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise ValueError(f'{name} = {list(values)}: must be 3 finite numbers')
        if attitude_model == 'euler' and abs(initial_attitude[1]) >= math.radians(89.0):
            raise ValueError(f'initial_attitude pitch = {initial_attitude[1]}: must be within '
                             '+-89 degrees with attitude_model euler (ZYX Euler angles are '
                             'singular at +-90); the quaternion model takes any attitude')
        self.vehicle = vehicle
        self.mode = mode
        self.attitude_model = attitude_model
        self.layout = LAYOUTS[attitude_model]
        self.physics_step = physics_step
        self.free_flight = mode == 'free_flight'
        # Only blade element momentum theory makes b and d depend on the inflow.
        self.inflow_dependent = self.free_flight and vehicle.thrust_model == 'bemt'
        self._derivative = make_derivative(vehicle, self.free_flight, attitude_model)
        self._b = vehicle.thrust_coefficient
        self._d = vehicle.drag_coefficient
        hover = vehicle.hover_rotor_speed
        self.hover_voltage = vehicle.motor.steady_voltage(hover, self._d)
        self._voltages = (self.hover_voltage,) * 4
        attitude = [float(v) for v in initial_attitude]
        if attitude_model == 'quaternion':
            attitude = list(quaternion_from_euler(*attitude))
        state = attitude + [float(v) for v in initial_rates] + [hover] * 4
        if self.free_flight:
            state += [float(v) for v in initial_position] + [0.0, 0.0, 0.0]
        assert len(state) == self.layout.size(self.free_flight)
        self.state = state
        self._rotor_indices = tuple(range(self.layout.rotors.start, self.layout.rotors.stop))
        self.steps = 0
        self.disturbances = DisturbanceSchedule()
        self.disturbance: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def advance(self, voltages: Sequence[float], duration: float) -> None:
        """Hold ``voltages`` [V] for ``duration`` seconds of simulated time."""
        self.advance_steps(voltages, self.steps_for(duration))

    def advance_steps(self, voltages: Sequence[float], count: int) -> None:
        """Hold ``voltages`` for ``count`` physics steps."""
        if len(voltages) != 4 or not all(math.isfinite(v) for v in voltages):
            raise ValueError(f'voltages = {list(voltages)}: must be 4 finite numbers')
        motor = self.vehicle.motor
        held = tuple(min(max(float(v), motor.voltage_min), motor.voltage_max)
                     for v in voltages)
        self._voltages = held
        derivative, dt = self._derivative, self.physics_step
        rotors = self._rotor_indices
        quaternion = self.attitude_model == 'quaternion'
        for _ in range(count):
            if self.inflow_dependent:
                self._update_rotor_factors()
            if self.disturbances.pulses:
                self.disturbance = self.disturbances.torque_at(self.time)
            state = rk4_step(derivative, self.state, dt, held, self._b, self._d,
                             self.disturbance)
            for index in rotors:
                if state[index] < 0.0:
                    state[index] = 0.0
            if quaternion:
                # Project back onto the unit sphere (RK4 drifts off it by O(dt^5) a step).
                state[0:4] = normalized_quaternion(*state[0:4])
            self.state = state
            self.steps += 1

    def rotation(self) -> tuple[tuple[float, ...], ...]:
        """Body-to-world rotation matrix now (exact at any attitude with the quaternion)."""
        if self.attitude_model == 'quaternion':
            return rotation_matrix_from_quaternion(*self.state[0:4])
        return rotation_matrix(*self.state[0:3])

    def euler_angles(self) -> tuple[float, float, float]:
        """
        Roll, pitch, yaw [rad] now.

        Quaternion model: roll, yaw in [-pi, pi], pitch in [-pi/2, pi/2]. Euler model: the
        integrated angles themselves (not wrapped), as in the first releases.
        """
        if self.attitude_model == 'quaternion':
            return euler_from_quaternion(*self.state[0:4])
        roll, pitch, yaw = self.state[0:3]
        return roll, pitch, yaw

    def _update_rotor_factors(self) -> None:
        """Refresh b and d from the inflow the vehicle's velocity causes (held for a step)."""
        layout = self.layout
        vx, vy, vz = self.state[layout.velocity]
        rot = self.rotation()
        body = [rot[0][i] * vx + rot[1][i] * vy + rot[2][i] * vz for i in range(3)]
        mean_speed = sum(self.state[layout.rotors]) / 4.0
        self._b, self._d = rotor_factors(self.vehicle.rotor, mean_speed,
                                         math.hypot(body[0], body[1]), body[2])

    def snapshot(self) -> PlantState:
        """Measurements at the current instant."""
        layout = self.layout
        p, q, r = self.state[layout.rates]
        w1, w2, w3, w4 = self.state[layout.rotors]
        roll, pitch, yaw = self.euler_angles()
        if self.attitude_model == 'quaternion':
            qx, qy, qz, qw = self.state[0:4]
            orientation = (qx, qy, qz, qw)
            gravity_z = self.rotation()[2]  # world z in the body frame = third row of R
        else:
            orientation = quaternion_from_euler(roll, pitch, yaw)
            gravity_z = (-math.sin(pitch), math.sin(roll) * math.cos(pitch),
                         math.cos(roll) * math.cos(pitch))
        g = self.vehicle.gravity
        if self.free_flight:
            thrust = self._b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)
            force = (0.0, 0.0, thrust / self.vehicle.mass)
            position = tuple(self.state[layout.position])
            velocity = tuple(self.state[layout.velocity])
        else:
            # Held on the test stand: the accelerometer reads the stand's reaction to gravity.
            force = (gravity_z[0] * g, gravity_z[1] * g, gravity_z[2] * g)
            position = velocity = (0.0, 0.0, 0.0)
        return PlantState(
            time=self.time, time_ns=self.time_ns, roll=roll, pitch=pitch, yaw=yaw,
            orientation=orientation,  # type: ignore[arg-type]
            angular_velocity=(p, q, r), specific_force=force,  # type: ignore[arg-type]
            rotor_speeds=(w1, w2, w3, w4), voltages=self._voltages,
            position=position, velocity=velocity,  # type: ignore[arg-type]
            thrust_coefficient=self._b, drag_coefficient=self._d)
