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
from typing import Optional, Sequence

from quad_msgs_util.attitude_math import (euler_from_quaternion, normalized_quaternion,
                                          quaternion_from_euler, rotation_matrix,
                                          rotation_matrix_from_quaternion)
from quad_msgs_util.propeller_model import rotor_factors
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.disturbance import DisturbanceSchedule
from quad_plant.dynamics import ATTITUDE_MODELS, LAYOUTS, make_derivative
from quad_plant.integrator import rk4_step
from quad_plant.realism.config import RealismConfig
from quad_plant.realism.plant_models import PlantRealism
from quad_plant.realism.rotor_dynamics import make_realistic_derivative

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
                 attitude_model: str = 'quaternion',
                 realism: Optional[RealismConfig] = None, imu_rate: Optional[float] = None,
                 vehicle_index: int = 0) -> None:
        """
        Build the plant at rest at its hover speed.

        ``realism`` (quad_plant.realism, off when None or inactive) adds sensor, power, fault
        and wind models; ``imu_rate`` [Hz] is the rate the IMU samples at (the plant's publish
        rate), ``vehicle_index`` picks the vehicle's own random streams.
        """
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
        #: The realism models (None: off, the plant of the paper, bit for bit).
        self.realism: Optional[PlantRealism] = None
        self._realistic_derivative = None
        self._drag_force = (0.0, 0.0, 0.0)
        if realism is not None and realism.active:
            self.realism = PlantRealism(realism, vehicle, self.free_flight, physics_step,
                                        imu_rate, self.snapshot().orientation, vehicle_index)
            if self.realism.per_rotor:
                if attitude_model != 'quaternion':
                    raise ValueError(f'attitude_model = {attitude_model!r}: realism faults and '
                                     'free-flight drag need attitude_model quaternion')
                self._realistic_derivative = make_realistic_derivative(vehicle,
                                                                       self.free_flight)
            if self.realism.is_sample_step(0):
                self.realism.measure(0, self.snapshot())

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
        if self.realism is not None:
            self._advance_with_realism(held, count)
            return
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

    def _advance_with_realism(self, held: tuple[float, ...], count: int) -> None:
        """
        :meth:`advance_steps` with the realism models (quad_plant.realism.plant_models).

        Per step: applied voltages (stuck motors, battery cap), fault factors, one wind step
        and the drag of that instant (held over the step, as the disturbance pulse is), the
        RK4 step, the battery's draw, and the IMU sample when one falls due.
        """
        models = self.realism
        assert models is not None
        dt = self.physics_step
        layout = self.layout
        rotors = self._rotor_indices
        quaternion = self.attitude_model == 'quaternion'
        realistic = self._realistic_derivative
        for _ in range(count):
            step = self.steps
            if self.inflow_dependent:
                self._update_rotor_factors()
            if self.disturbances.pulses:
                self.disturbance = self.disturbances.torque_at(self.time)
            voltages = models.applied_voltages(step, held)
            speeds = self.state[layout.rotors]
            torque = self.disturbance
            if models.aerodynamic:
                velocity = self.state[layout.velocity] if self.free_flight else (0.0, 0.0, 0.0)
                force, drag_torque = models.aerodynamic_wrench(
                    self.rotation(), velocity, self.state[layout.rates], speeds)
                self._drag_force = force
                torque = (torque[0] + drag_torque[0], torque[1] + drag_torque[1],
                          torque[2] + drag_torque[2])
            if realistic is not None:
                torque_scale, thrust_scale, drag_scale = models.scales(step)
                state = rk4_step(realistic, self.state, dt, voltages, self._b, self._d,
                                 torque, torque_scale, thrust_scale, drag_scale,
                                 self._drag_force)
            else:
                state = rk4_step(self._derivative, self.state, dt, voltages, self._b,
                                 self._d, torque)
            for index in rotors:
                if state[index] < 0.0:
                    state[index] = 0.0
            if quaternion:
                state[0:4] = normalized_quaternion(*state[0:4])
            models.draw_power(step, voltages, speeds)
            self.state = state
            self.steps += 1
            self._voltages = voltages
            if models.is_sample_step(self.steps):
                models.measure(self.steps, self.snapshot())

    @property
    def sensor_delay_line(self) -> bool:
        """Whether the IMU goes through the realism pipeline (noise, estimate, rate, delay)."""
        return self.realism is not None and self.realism.imu is not None

    def take_due_states(self) -> list[PlantState]:
        """
        Return the measured states whose transport delay has elapsed now, oldest first.

        Each is stamped with its measurement time (``time_ns``), its imu fields measured (noise,
        bias, estimated orientation), the rest the truth at that instant. Only with
        :attr:`sensor_delay_line`; otherwise the state is :meth:`snapshot`.
        """
        assert self.realism is not None
        return self.realism.due_states(self.steps)

    def steps_to_next_state(self) -> int:
        """Physics steps until the next measured state leaves the delay line (>= 1)."""
        assert self.realism is not None
        return self.realism.steps_to_next_state(self.steps)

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
            mass = self.vehicle.mass
            if self._realistic_derivative is None:
                thrust = self._b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)
                force = (0.0, 0.0, thrust / mass)
            else:
                # Per-rotor thrust (faults) and the drag force held over the last step.
                thrust_scale = self.realism.scales(max(self.steps - 1, 0))[1]  # type: ignore
                thrust = self._b * sum(s * w * w for s, w in zip(
                    thrust_scale, (w1, w2, w3, w4)))
                fx, fy, fz = self._drag_force
                force = (fx / mass, fy / mass, (thrust + fz) / mass)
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
