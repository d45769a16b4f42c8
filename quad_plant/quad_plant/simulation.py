"""
The plant's simulation loop: one object shared by the in-process runner and the node.

The plant node and the in-process closed loop both call :meth:`Simulation.advance`
with the same voltages and durations, so a lockstep run over DDS reproduces an
in-process run exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from quad_plant.aerodynamics import rotor_factors
from quad_plant.attitude import quaternion_from_euler, rotation_matrix
from quad_plant.disturbance import DisturbanceSchedule
from quad_plant.dynamics import (ATTITUDE_STATE_SIZE, FREE_FLIGHT_STATE_SIZE,
                                 make_derivative)
from quad_plant.integrator import rk4_step
from quad_plant.vehicle import VehicleParameters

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


class Simulation:
    """Quadrotor plant advanced by fixed RK4 steps with a zero-order hold on voltages."""

    def __init__(self, vehicle: VehicleParameters, mode: str = 'attitude',
                 physics_step: float = 1e-3,
                 initial_attitude: Sequence[float] = (0.0, 0.0, 0.0),
                 initial_rates: Sequence[float] = (0.0, 0.0, 0.0),
                 initial_position: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        if mode not in MODES:
            raise ValueError(f'mode = {mode!r}: must be one of {", ".join(MODES)}')
        if not (math.isfinite(physics_step) and 0.0 < physics_step <= 0.01):
            raise ValueError(f'physics_step = {physics_step}: must be in (0, 0.01] s')
        for name, values in (('initial_attitude', initial_attitude),
                             ('initial_rates', initial_rates),
                             ('initial_position', initial_position)):
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise ValueError(f'{name} = {list(values)}: must be 3 finite numbers')
        if abs(initial_attitude[1]) >= math.radians(89.0):
            raise ValueError(f'initial_attitude pitch = {initial_attitude[1]}: must be within '
                             '+-89 degrees (ZYX Euler angles are singular at +-90)')
        self.vehicle = vehicle
        self.mode = mode
        self.physics_step = physics_step
        self.free_flight = mode == 'free_flight'
        # Only blade element momentum theory makes b and d depend on the inflow.
        self.inflow_dependent = self.free_flight and vehicle.thrust_model == 'bemt'
        self._derivative = make_derivative(vehicle, self.free_flight)
        self._b = vehicle.thrust_coefficient
        self._d = vehicle.drag_coefficient
        hover = vehicle.hover_rotor_speed
        self.hover_voltage = vehicle.motor.steady_voltage(hover, self._d)
        self._voltages = (self.hover_voltage,) * 4
        state = list(initial_attitude) + list(initial_rates) + [hover] * 4
        if self.free_flight:
            state += list(initial_position) + [0.0, 0.0, 0.0]
        assert len(state) == (FREE_FLIGHT_STATE_SIZE if self.free_flight
                              else ATTITUDE_STATE_SIZE)
        self.state = state
        self.steps = 0
        self.disturbances = DisturbanceSchedule()
        self.disturbance: tuple[float, float, float] = (0.0, 0.0, 0.0)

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
        for _ in range(count):
            if self.inflow_dependent:
                self._update_rotor_factors()
            if self.disturbances.pulses:
                self.disturbance = self.disturbances.torque_at(self.time)
            state = rk4_step(derivative, self.state, dt, held, self._b, self._d,
                             self.disturbance)
            for index in (6, 7, 8, 9):
                if state[index] < 0.0:
                    state[index] = 0.0
            self.state = state
            self.steps += 1

    def _update_rotor_factors(self) -> None:
        """Refresh b and d from the inflow the vehicle's velocity causes (held for a step)."""
        roll, pitch, yaw = self.state[0:3]
        vx, vy, vz = self.state[13:16]
        rot = rotation_matrix(roll, pitch, yaw)
        body = [rot[0][i] * vx + rot[1][i] * vy + rot[2][i] * vz for i in range(3)]
        mean_speed = sum(self.state[6:10]) / 4.0
        self._b, self._d = rotor_factors(self.vehicle.rotor, mean_speed,
                                         math.hypot(body[0], body[1]), body[2])

    def snapshot(self) -> PlantState:
        """Measurements at the current instant."""
        roll, pitch, yaw, p, q, r, w1, w2, w3, w4 = self.state[:10]
        g = self.vehicle.gravity
        if self.free_flight:
            thrust = self._b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)
            force = (0.0, 0.0, thrust / self.vehicle.mass)
            position = tuple(self.state[10:13])
            velocity = tuple(self.state[13:16])
        else:
            # Held on the test stand: the accelerometer reads the stand's reaction to gravity.
            force = (-math.sin(pitch) * g, math.sin(roll) * math.cos(pitch) * g,
                     math.cos(roll) * math.cos(pitch) * g)
            position = velocity = (0.0, 0.0, 0.0)
        return PlantState(
            time=self.time, time_ns=self.time_ns, roll=roll, pitch=pitch, yaw=yaw,
            orientation=quaternion_from_euler(roll, pitch, yaw),
            angular_velocity=(p, q, r), specific_force=force,
            rotor_speeds=(w1, w2, w3, w4), voltages=self._voltages,
            position=position, velocity=velocity,
            thrust_coefficient=self._b, drag_coefficient=self._d)
