"""
The in-process closed loop for N vehicles: batched plant, law, thrust feed-forward, mixer.

Step for step what :func:`quad_control.simulation.closed_loop.run_closed_loop` does for one vehicle
(snapshot, IMU quaternion to Euler angles, reference at the stamp's time, law, tilt-compensated
thrust, mixer with saturation, voltages held for one control period), with one array axis
over vehicles. Each vehicle has its own plant vehicle, controller vehicle (a model mismatch
is a different file for the two), gains or fuzzy scales, initial attitude and rates,
reference and torque pulses; the clock, physics step and control period are common.

Agreement with the scalar loop and speed: docs/BATCHED.md. Not covered: switching laws at
run time (no cross-fade), body-rate references. The realism models (per vehicle, through the
plant) as run_closed_loop: with the realism IMU the law sees each measured state as it
leaves the delay line, stamped with its measurement time (BatchedSimulation.measured_state).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Optional, Sequence, Union

import numpy as np

from quad_control.batched.fuzzy_lyapunov import BatchedFuzzyLyapunovLaw
from quad_control.batched.geometric import BatchedGeometricLaw
from quad_control.batched.lqr import BatchedLqrLaw
from quad_control.batched.lyapunov import BatchedLyapunovLaw
from quad_control.batched.mixer import BatchedMixer
from quad_control.batched.pid import BatchedPidLaw
from quad_control.batched.reference import BatchedReference
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.batched_dynamics import BatchedSimulation, euler_from_quaternions

BatchedLaw = Union[BatchedLyapunovLaw, BatchedFuzzyLyapunovLaw, BatchedLqrLaw, BatchedPidLaw,
                   BatchedGeometricLaw]
#: The laws the batched core has: every law of attitude_controller.LAWS.
BATCHED_LAWS = ('lyapunov', 'fuzzy', 'lqr', 'pid', 'geometric')
#: What :meth:`BatchedClosedLoop.run` can record, one (K, rows, N) array each (K updates).
RECORDS = ('angles', 'rates', 'reference', 'reference_rates', 'torque', 'thrust',
           'voltages', 'saturated', 'rotor_speeds', 'measured_angles')
# With the realism IMU 'angles' and 'rotor_speeds' are the truth at each measured state's
# instant (the plant's attitude and rotor_speeds topics, run_closed_loop's log.plant), and
# 'measured_angles' what the law saw; without it the two angle records are the same.


@dataclass
class BatchedLog:
    """One sample per control update: ``times`` (K,) and the recorded arrays (K, rows, N)."""

    times: np.ndarray
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """Return one recorded array."""
        return self.arrays[name]


class BatchedClosedLoop:
    """Plant, law and mixer of N vehicles advanced together."""

    def __init__(self, plant: BatchedSimulation,
                 controller_vehicles: Sequence[VehicleParameters], law: BatchedLaw,
                 reference: BatchedReference, control_period: float,
                 tilt_compensation: bool = True, max_tilt_compensation: float = 1.2) -> None:
        n = plant.count
        for name, size in (('controller_vehicles', len(controller_vehicles)),
                           ('law', law.count), ('reference', reference.count)):
            if size != n:
                raise ValueError(f'{name}: {size} vehicles for a plant of {n}: must be equal')
        self.plant = plant
        self.law = law
        self.reference = reference
        self.mixer = BatchedMixer(controller_vehicles)
        self.steps_per_control = plant.steps_for(control_period)
        self.control_period = control_period
        self.arm = np.array([v.arm_length for v in controller_vehicles], dtype=np.float64)
        self.weight = np.array([v.mass * v.gravity for v in controller_vehicles])
        self.tilt_compensation = tilt_compensation
        self.min_tilt_cosine = math.cos(max_tilt_compensation)
        if plant.sensor_delay_line and plant.realism.period_steps != self.steps_per_control:
            raise ValueError(f'realism IMU period {plant.realism.period_steps} physics steps: '
                             f'must be the control period ({self.steps_per_control}): the '
                             'law answers every IMU sample')

    def update(self) -> dict[str, Any]:
        """One control update at the plant's current time; returns what it computed."""
        plant = self.plant
        # The truth now, or with the realism IMU the last measured state (its stamp).
        time_ns, quaternions, rates = plant.measured_state()
        t = time_ns * 1e-9
        angles = euler_from_quaternions(quaternions)
        true_angles = (euler_from_quaternions(plant.measured_truth()[0])
                       if plant.sensor_delay_line else angles)
        reference, reference_rates = self.reference.sample(t)
        cosines = (np.cos(angles[0]), np.cos(angles[1]))
        law = self.law
        if isinstance(law, BatchedPidLaw):
            torque = law.torques(angles, rates, reference, reference_rates, cosines, time=t)
        elif isinstance(law, BatchedGeometricLaw):  # R from the IMU quaternion (orientation)
            torque = law.torques(angles, rates, reference, reference_rates, cosines,
                                 quaternions=quaternions)
        else:
            torque = law.torques(angles, rates, reference, reference_rates, cosines)
        arm = self.arm
        u1, u2, u3 = torque[0] / arm, torque[1] / arm, -torque[2]
        if self.tilt_compensation:
            tilt = cosines[0] * cosines[1]
            thrust = self.weight / np.maximum(tilt, self.min_tilt_cosine)
        else:
            thrust = self.weight
        mixed = self.mixer.mix(thrust, u1, u2, u3)
        if isinstance(law, BatchedPidLaw):
            # AttitudeController: anti-windup from the mixer's cut, in body-torque signs
            signs = self.mixer.axis_saturation(thrust, u1, u2, u3, mixed)
            signs[2] = -signs[2]
            law.observe_saturation(signs)
        return {'time': t, 'angles': angles, 'true_angles': true_angles, 'rates': rates,
                'reference': reference,
                'reference_rates': reference_rates, 'torque': torque, 'thrust': thrust,
                'mixed': mixed}

    def run(self, duration: float, record: Sequence[str] = ()) -> BatchedLog:
        """Run ``duration`` seconds: round(duration / control period) updates (run_closed_loop)."""
        unknown = [r for r in record if r not in RECORDS]
        if unknown:
            raise ValueError(f'record: {unknown[0]!r}: allowed: {", ".join(RECORDS)}')
        count = round(duration / self.control_period)
        if self.plant.sensor_delay_line:  # realism IMU: run_closed_loop's measured schedule
            count = self.plant.measured_updates(duration)
        n = self.plant.count
        rows = {'angles': 3, 'rates': 3, 'reference': 3, 'reference_rates': 3, 'torque': 3,
                'thrust': 1, 'voltages': 4, 'saturated': 1, 'rotor_speeds': 4,
                'measured_angles': 3}
        arrays = {name: np.empty((count, rows[name], n),
                                 dtype=bool if name == 'saturated' else np.float64)
                  for name in record}
        times = np.empty(count)
        steps = self.steps_per_control
        for k in range(count):
            if arrays:
                rotor_speeds = self.plant.measured_truth()[1].copy()
            out = self.update()
            times[k] = out['time']
            mixed = out['mixed']
            for name, array in arrays.items():
                if name == 'voltages':
                    array[k] = mixed.voltages
                elif name == 'saturated':
                    array[k, 0] = mixed.saturated
                elif name == 'thrust':  # the collective thrust command (control_effort force.z)
                    array[k, 0] = out['thrust']
                elif name == 'rotor_speeds':
                    array[k] = rotor_speeds
                elif name == 'angles':
                    array[k] = np.stack(out['true_angles'])
                elif name == 'measured_angles':
                    array[k] = np.stack(out['angles'])
                else:
                    array[k] = out[name]
            self.plant.advance_steps(mixed.voltages, steps)
        return BatchedLog(times, arrays)


def closed_loop_from_scenarios(scenarios: Sequence[Any],
                               plant_vehicles: Optional[Sequence[VehicleParameters]] = None,
                               controller_vehicles: Optional[Sequence[VehicleParameters]]
                               = None, fuzzy_scales: Optional[Sequence[Any]] = None,
                               realism: Optional[Sequence[Any]] = None,
                               vehicle_indices: Optional[Sequence[int]] = None
                               ) -> BatchedClosedLoop:
    """
    One batched loop flying each of ``scenarios`` (simulation.scenario.Scenario) as a vehicle.

    They must agree on the law, mode, physics step and control rate (the batch has one clock);
    vehicles, gains, initial attitude, setpoint or trajectory and disturbance are each their
    own. ``plant_vehicles`` / ``controller_vehicles`` override the scenarios' files (e.g.
    randomised parameters); ``fuzzy_scales`` as in :class:`BatchedFuzzyLyapunovLaw`.
    ``realism`` (one RealismConfig or None per vehicle) overrides the scenarios' ``realism:``
    sections; ``vehicle_indices`` pick each vehicle's random streams (default 0..N-1: vehicle
    k is the scalar plant with ``vehicle_index=k``).
    """
    from quad_msgs_util.vehicle_parameters import load_vehicle
    if not scenarios:
        raise ValueError('scenarios: must be at least one')
    first = scenarios[0]
    for k, s in enumerate(scenarios):
        for key in ('controller', 'mode', 'physics_step', 'control_rate', 'fuzzy_file'):
            if getattr(s, key) != getattr(first, key):
                raise ValueError(f'scenarios[{k}] ({s.name}): {key} = {getattr(s, key)!r}: '
                                 f'must equal that of scenarios[0] ({getattr(first, key)!r}) '
                                 'in one batch')
    if first.controller not in BATCHED_LAWS:
        raise ValueError(f'controller = {first.controller!r}: batched laws: '
                         f'{", ".join(BATCHED_LAWS)}')
    cache: dict[str, VehicleParameters] = {}

    def vehicle(path: str) -> VehicleParameters:
        if path not in cache:
            cache[path] = load_vehicle(path)
        return cache[path]

    plants = list(plant_vehicles) if plant_vehicles is not None else [
        vehicle(s.vehicle_file) for s in scenarios]
    controllers = list(controller_vehicles) if controller_vehicles is not None else [
        vehicle(s.controller_vehicle_file) for s in scenarios]
    plant = BatchedSimulation(plants, first.mode, first.physics_step,
                              initial_attitudes=[s.initial_attitude for s in scenarios],
                              disturbances=[[s.disturbance] if s.disturbance is not None
                                            else [] for s in scenarios],
                              realism=(list(realism) if realism is not None
                                       else [s.realism for s in scenarios]),
                              imu_rate=first.control_rate, vehicle_indices=vehicle_indices)
    setpoints = np.array([s.setpoint if s.setpoint is not None else (0.0, 0.0, 0.0)
                          for s in scenarios], dtype=np.float64).T
    built: dict[str, Any] = {}  # one trajectory object per distinct specification

    def trajectory(s: Any) -> Any:
        if s.trajectory is None:
            return None
        key = repr((sorted(s.trajectory.items()), s.duration))
        if key not in built:
            built[key] = s.build_trajectory()
        return built[key]

    reference = BatchedReference(setpoints, [trajectory(s) for s in scenarios])
    if first.controller == 'lyapunov':
        law: BatchedLaw = BatchedLyapunovLaw(controllers, [s.gains for s in scenarios])
    elif first.controller in ('lqr', 'pid', 'geometric'):
        kind = {'lqr': BatchedLqrLaw, 'pid': BatchedPidLaw,
                'geometric': BatchedGeometricLaw}[first.controller]
        prefix = f'{first.controller}.'
        law = kind(controllers, [{k: v for k, v in s.law_parameters.items()
                                  if k.startswith(prefix)} for s in scenarios])
    else:
        from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file
        systems = load_fuzzy_controller_file(first.fuzzy_file or default_fuzzy_file())
        law = BatchedFuzzyLyapunovLaw(controllers, systems, fuzzy_scales)
    return BatchedClosedLoop(plant, controllers, law, reference, first.control_period)
