"""
The realism models of one simulated vehicle, as quad_plant.simulation.Simulation uses them.

:class:`PlantRealism` builds, from a :class:`~quad_plant.realism.config.RealismConfig`, the models
that are on (and only those) with their own random streams (realism/streams.py: seed, vehicle
index, model), and gives the simulation what each physics step needs, in this order:

1. :meth:`PlantRealism.applied_voltages`: the held command, a stuck motor's voltage in its place,
   then capped by the pack's terminal voltage of the previous step (the saturation is counted
   and shows in ``rotor_speeds`` effort, which carries the applied voltages);
2. :meth:`PlantRealism.scales`: the per-rotor torque, thrust and drag factors of the faults in
   force (tuples, cached between fault edges);
3. :meth:`PlantRealism.aerodynamic_wrench`: one wind step and the drag force and torque of the
   relative air velocity (on the test stand the torque only);
4. after the RK4 step, :meth:`PlantRealism.draw_power`: the battery delivers the motors'
   electrical power over the step (a dead motor draws nothing);
5. at every IMU sample step, :meth:`PlantRealism.measure`: noise, bias, the orientation estimate,
   and the transport delay line of the measured states.

Time is counted in whole physics steps throughout, so the same seed gives the same samples at
the same steps: deterministic in lockstep.
"""

from __future__ import annotations

from dataclasses import replace
import math
from typing import Any, Optional, Sequence, TYPE_CHECKING

from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.realism.battery import Battery, BatteryStateFields
from quad_plant.realism.config import RealismConfig
from quad_plant.realism.delay import DelayLine
from quad_plant.realism.faults import FaultEvent, FaultSchedule
from quad_plant.realism.imu import ImuPipeline
from quad_plant.realism.streams import model_generator
from quad_plant.realism.wind import DragParameters, rotor_positions, WindField

if TYPE_CHECKING:  # pragma: no cover - import cycle at run time
    from quad_plant.simulation import PlantState

ONES = (1.0, 1.0, 1.0, 1.0)
#: Simulated time between two BatteryState messages (10 Hz), in the node and in-process.
BATTERY_PERIOD_NS = 100_000_000
#: Wind steps drawn at once (WindField.series: the same numbers as one step at a time).
WIND_BLOCK = 1000


def drag_wrench_scalar(drag: DragParameters, hubs: Sequence[Sequence[float]],
                       air: Sequence[float], rates: Sequence[float],
                       speeds: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """
    :func:`quad_plant.realism.wind.drag_wrench` of one vehicle in plain floats (per step).

    numpy's cross products cost ten times the RK4 step at this size; a test checks both agree.
    """
    vx, vy, vz = air
    p, q, r = rates
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    cx, cy, cz = drag.body
    body = (-speed * cx * vx, -speed * cy * vy, -speed * cz * vz)
    kd, kz = drag.rotor
    fx, fy, fz = body
    ox, oy, oz = drag.centre_of_pressure
    tx = oy * body[2] - oz * body[1]
    ty = oz * body[0] - ox * body[2]
    tz = ox * body[1] - oy * body[0]
    for (hx, hy, hz), w in zip(hubs, speeds):
        lx = vx + q * hz - r * hy
        ly = vy + r * hx - p * hz
        lz = vz + p * hy - q * hx
        gx, gy, gz = -w * kd * lx, -w * kd * ly, -w * kz * lz
        fx += gx
        fy += gy
        fz += gz
        tx += hy * gz - hz * gy
        ty += hz * gx - hx * gz
        tz += hx * gy - hy * gx
    return (fx, fy, fz), (tx, ty, tz)


class PlantRealism:
    """The realism models of one vehicle (see the module docstring)."""

    def __init__(self, config: RealismConfig, vehicle: VehicleParameters, free_flight: bool,
                 physics_step: float, imu_rate: Optional[float],
                 initial_orientation: Sequence[float], vehicle_index: int = 0) -> None:
        config.check_plant_mode('free_flight' if free_flight else 'attitude')
        self.config = config
        self.vehicle = vehicle
        self.free_flight = free_flight
        self.physics_step = physics_step
        motor = vehicle.motor
        self._voltage_min = motor.voltage_min
        self._back_emf = motor.back_emf_constant * motor.gear_ratio
        self._resistance = motor.resistance
        # -- faults
        self.faults = FaultSchedule(config.faults, physics_step) if config.faults else None
        self._has_stuck = any(f.kind == 'stuck' for f in config.faults)
        self._edges = sorted({e.step for e in self.faults.events}) if self.faults else []
        self._scales: tuple[tuple[float, ...], ...] = (ONES, ONES, ONES)
        self._scales_valid_until = -1
        self._reported_step = -1
        self.fault_events: list[FaultEvent] = []
        #: Whether the simulation needs the per-rotor derivative (realism/rotor_dynamics.py).
        self.per_rotor = self.faults is not None
        # -- battery
        self.battery = Battery(config.battery) if config.battery.enabled else None
        self.limited_steps = 0
        self._next_battery_ns = 0
        # -- wind and drag
        self.drag = config.drag
        self.aerodynamic = not config.drag.neutral
        self.wind = (WindField(config.wind, physics_step,
                               [model_generator(config.seed, vehicle_index, 'wind')])
                     if config.wind.enabled and self.aerodynamic else None)
        self.per_rotor = self.per_rotor or (free_flight and self.aerodynamic)
        self.wind_velocity = (0.0, 0.0, 0.0)
        self._hubs = tuple(tuple(map(float, row)) for row in
                           rotor_positions(vehicle.arm_length, config.drag.rotor_height))
        self._wind_block: list[tuple[float, float, float]] = []
        # -- IMU
        imu, orientation = config.imu, config.orientation
        self.imu: Optional[ImuPipeline] = None
        self.states: Optional[DelayLine[Any]] = None
        if imu.noisy or imu.delay > 0.0 \
                or orientation.estimator != 'exact':
            if imu_rate is None and imu.update_rate is None:
                raise ValueError('realism.imu: the IMU rate is needed (the publish rate of '
                                 'the plant) to sample the IMU')
            self.imu = ImuPipeline(imu, orientation, physics_step,
                                   imu.update_rate if imu_rate is None else imu_rate,
                                   [model_generator(config.seed, vehicle_index, 'imu')],
                                   [list(initial_orientation)])
            self.states = DelayLine(self.imu.delay_steps)

    # -- per physics step ------------------------------------------------------------------
    def applied_voltages(self, step: int, held: Sequence[float]) -> tuple[float, ...]:
        """Voltages the motors get at ``step``: stuck motors hold theirs, the pack caps all."""
        u = tuple(held)
        if self._has_stuck:
            assert self.faults is not None
            u = tuple(float(v) for v in self.faults.applied_voltages(step, u))
        if self.battery is not None:
            limit = max(float(self.battery.voltage[0]), self._voltage_min)
            if any(v > limit for v in u):
                self.limited_steps += 1
                u = tuple(min(v, limit) for v in u)
        return u

    def scales(self, step: int) -> tuple[tuple[float, ...], ...]:
        """(torque, thrust, drag) factors of the four rotors at ``step`` (all ones: healthy)."""
        if self.faults is not None and step > self._scales_valid_until:
            found = self.faults.scales(step)
            self._scales = (tuple(map(float, found.torque)), tuple(map(float, found.thrust)),
                            tuple(map(float, found.drag)))
            later = [edge for edge in self._edges if edge > step]
            self._scales_valid_until = later[0] - 1 if later else math.inf  # type: ignore
        return self._scales

    def aerodynamic_wrench(self, rotation: Sequence[Sequence[float]],
                           velocity: Sequence[float], rates: Sequence[float],
                           speeds: Sequence[float]) -> tuple[tuple[float, ...],
                                                             tuple[float, ...]]:
        """
        Advance the wind one step; return the drag (force, torque) in body axes.

        ``rotation`` is body to world, ``velocity`` the world velocity (zeros on the stand).
        The air velocity is ``R^T (v - wind)``; on the test stand the force is dropped (the
        stand takes it).
        """
        if self.wind is not None:
            if not self._wind_block:
                block = self.wind.series(WIND_BLOCK)[:, 0, :]
                self._wind_block = [tuple(map(float, row)) for row in block[::-1]]
            self.wind_velocity = self._wind_block.pop()
        w = self.wind_velocity
        relative = [velocity[i] - w[i] for i in range(3)]
        air = [rotation[0][i] * relative[0] + rotation[1][i] * relative[1]
               + rotation[2][i] * relative[2] for i in range(3)]
        force, torque = drag_wrench_scalar(self.drag, self._hubs, air, rates, speeds)
        if not self.free_flight:
            force = (0.0, 0.0, 0.0)
        return force, torque

    def draw_power(self, step: int, voltages: Sequence[float], speeds: Sequence[float]) -> None:
        """Draw the motors' electrical power of this step from the battery (seed Eq. 2)."""
        if self.battery is None:
            return
        torque = self.scales(step)[0]
        power = 0.0
        for u, w, scale in zip(voltages, speeds, torque):
            if scale > 0.0:  # a dead motor (open circuit) draws nothing
                power += max(u * (u - self._back_emf * w) / self._resistance, 0.0)
        self.battery.step_power_one(power, self.physics_step)

    # -- IMU ---------------------------------------------------------------------------------
    def is_sample_step(self, step: int) -> bool:
        """Whether the IMU samples at ``step``."""
        return self.imu is not None and self.imu.is_sample_step(step)

    def measure(self, step: int, truth: 'PlantState') -> None:
        """Take the IMU sample of ``step`` from the true state; it leaves the delay line later."""
        assert self.imu is not None and self.states is not None
        rates, acceleration, orientation = self.imu.measure_one_fast(
            step, truth.angular_velocity, truth.specific_force, truth.orientation)
        self.states.push(step, replace(truth, orientation=orientation,  # type: ignore[arg-type]
                                       angular_velocity=rates, specific_force=acceleration))

    def due_states(self, step: int) -> list['PlantState']:
        """Measured states whose delay has elapsed at ``step``, oldest first."""
        return self.states.pop_due(step) if self.states is not None else []

    def steps_to_next_state(self, step: int) -> int:
        """Physics steps from ``step`` to the next release of a measured state (>= 1)."""
        assert self.imu is not None
        period, delay = self.imu.period_steps, self.imu.delay_steps
        index = max(0, -(-(step + 1 - delay) // period))
        return index * period + delay - step

    @property
    def imu_variances(self) -> tuple[float, float, float]:
        """Diagonal variances (orientation, angular velocity, acceleration) for sensor_msgs/Imu."""
        if self.imu is None:
            return (0.0, 0.0, 0.0)
        c = self.imu.covariances
        return (c.orientation[0], c.angular_velocity[0], c.linear_acceleration[0])

    # -- reports -----------------------------------------------------------------------------
    def take_fault_events(self, step: int) -> list[FaultEvent]:
        """Fault starts and ends at or before ``step`` not taken yet (each once)."""
        if self.faults is None:
            return []
        events = self.faults.events_between(self._reported_step, step)
        self._reported_step = step
        self.fault_events.extend(events)
        return events

    def active_faults(self, step: int) -> list[str]:
        """Descriptions of the faults in force at ``step``."""
        return [f.description for f in self.faults.active(step)] if self.faults else []

    def battery_fields(self) -> Optional[BatteryStateFields]:
        """Return the BatteryState values now (None without a battery)."""
        return self.battery.state_fields() if self.battery is not None else None

    def battery_due(self, time_ns: int) -> Optional[BatteryStateFields]:
        """
        Return the BatteryState values to publish after an advance to ``time_ns``, or None.

        The first advance publishes, then every :data:`BATTERY_PERIOD_NS` of simulated time:
        the plant node and the in-process loop call this after each advance, so their
        ``battery`` messages are the same.
        """
        if self.battery is None or time_ns < self._next_battery_ns:
            return None
        self._next_battery_ns = time_ns + BATTERY_PERIOD_NS
        return self.battery.state_fields()

    def status(self, step: int) -> dict[str, str]:
        """Key/values for /diagnostics: what is on, the battery, the faults."""
        c = self.config
        on = [name for name, flag in (
            ('imu', self.imu is not None), ('battery', self.battery is not None),
            ('faults', self.faults is not None), ('wind', self.wind is not None),
            ('drag', self.aerodynamic)) if flag]
        values = {'realism': ', '.join(on), 'realism_seed': str(c.seed)}
        if self.imu is not None:
            values['imu_delay_s'] = f'{self.imu.delay_steps * self.physics_step:g}'
            values['orientation'] = c.orientation.estimator
        if self.battery is not None:
            fields = self.battery.state_fields()
            values.update(battery_voltage=f'{fields.voltage:.3f}',
                          battery_current=f'{-fields.current:.3f}',
                          battery_soc=f'{fields.percentage:.4f}',
                          battery_limited_steps=str(self.limited_steps))
        if self.faults is not None:
            values['faults_active'] = '; '.join(self.active_faults(step)) or 'none'
            values['fault_events'] = str(len(self.fault_events))
            values['last_fault_event'] = (self.fault_events[-1].message if self.fault_events
                                          else '')
        return values
