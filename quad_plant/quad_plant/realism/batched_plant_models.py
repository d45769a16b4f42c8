"""
The realism models of N vehicles, as quad_plant.batched_dynamics.BatchedSimulation uses them.

The batched form of :class:`quad_plant.realism.plant_models.PlantRealism`: each vehicle has its
own :class:`~quad_plant.realism.config.RealismConfig` (None or inactive: off for it) and its own
random streams, ``model_generator(seed_k, vehicle_index_k, 'imu' | 'wind')`` of its own config's
seed and its own index, so vehicle k of a batch draws exactly the numbers the scalar
``Simulation(..., realism=config_k, vehicle_index=index_k)`` draws, in the same order: the wind's
five normals per physics step, the IMU's six turn-on normals once and twelve per sample. The
batch draws each vehicle's normals a block at a time from that vehicle's generator (a block of
k draws is the next k draws, as the scalar plant's blocks of 1000 are).

Per physics step the simulation calls, in the scalar plant's order (realism/plant_models.py):

1. :meth:`BatchedPlantRealism.applied_voltages`: stuck motors, then the battery cap;
2. :meth:`BatchedPlantRealism.scales`: per-rotor torque, thrust, drag factors (4, N);
3. :meth:`BatchedPlantRealism.aerodynamic_wrench`: one wind step, the drag (force, torque);
4. after the RK4 step :meth:`BatchedPlantRealism.draw_power`;
5. at IMU sample steps :meth:`BatchedPlantRealism.measure` (noise, Mahony, delay line).

Every expression is the plain-float one of the scalar path (``drag_wrench_scalar``,
``Battery.step_power_one``, ``WindField._series_one``, ``ImuNoise.sample_one_fast``) written
element-wise on (N,) rows, the same IEEE operations in the same order, so those models are bit
for bit the scalar ones. The Mahony filter runs the scalar plant's own numpy
:class:`~quad_plant.realism.orientation.MahonyFilter` on the rows of the vehicles sharing one
orientation config; its ``sin``, ``cos`` and norms on n rows instead of one may round
differently in the last bit (measured and tested in quad_plant/test/test_realism_batched.py).

Batch rules (one clock): the vehicles with an IMU pipeline (noise, an estimator or a delay)
share its sample period and delay; vehicles without one may join only when that delay is zero
(their state is then the truth at the same instants, as the scalar loop's snapshot).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from typing import Deque, Optional, Sequence

import numpy as np

from quad_msgs_util.attitude_math import rotation_matrix_from_quaternion
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.realism.config import RealismConfig
from quad_plant.realism.faults import FaultSchedule
from quad_plant.realism.imu import ImuNoise
from quad_plant.realism.orientation import MahonyFilter, OrientationConfig
from quad_plant.realism.streams import model_generator
from quad_plant.realism.wind import DragParameters, DRAWS_PER_STEP, rotor_positions, WindField

#: Largest random-number block held per model [bytes]: the rows of one block for all vehicles.
BLOCK_BYTES = 32 * 1024 * 1024
#: Normals one IMU sample draws per vehicle (ImuNoise: 3 + 3 white, 3 + 3 walk).
IMU_DRAWS = 12


def _rows(values: Sequence[float]) -> np.ndarray:
    return np.array([float(v) for v in values], dtype=np.float64)


def _block_rows(draws: int, vehicles: int) -> int:
    """Return the steps (or samples) per random block: at most BLOCK_BYTES, 8 to 1000."""
    return int(min(1000, max(8, BLOCK_BYTES // (8 * draws * max(vehicles, 1)))))


@dataclass(frozen=True)
class BatchedMeasurement:
    """One IMU sample of all vehicles, released ``delay`` steps after it was measured."""

    step: int
    time_ns: int
    orientation: np.ndarray      # (4, N) measured (exact or Mahony) x, y, z, w
    angular_velocity: np.ndarray  # (3, N) measured gyro [rad/s]
    specific_force: np.ndarray    # (3, N) measured accelerometer [m/s^2]
    #: The truth of the same instant (what the plant's attitude and rotor_speeds topics carry
    #: with the sample, as the scalar plant's measured PlantState keeps roll, pitch, yaw).
    true_orientation: np.ndarray  # (4, N)
    rotor_speeds: np.ndarray      # (4, N) [rad/s]


class _NormalBlocks:
    """Standard normals of the vehicles in ``columns``, (draws, N) per call, drawn in blocks."""

    def __init__(self, generators: Sequence[np.random.Generator], columns: np.ndarray,
                 draws: int, vehicles: int) -> None:
        self.generators = list(generators)
        self.columns = columns
        self.draws = draws
        self.vehicles = vehicles
        self.rows = _block_rows(draws, vehicles)
        self._block = np.zeros((0, draws, vehicles))
        self._next = 0

    def take(self) -> np.ndarray:
        """Return the next (draws, N) normals (zeros in the columns of other vehicles)."""
        if self._next >= self._block.shape[0]:
            # Written column by column: measured faster than a contiguous fill and a transpose.
            block = np.zeros((self.rows, self.draws, self.vehicles))
            for g, k in zip(self.generators, self.columns):
                block[:, :, k] = g.standard_normal((self.rows, self.draws))
            self._block, self._next = block, 0
        row = self._block[self._next]
        self._next += 1
        return row


class BatchedPlantRealism:
    """The realism models of N vehicles (see the module docstring); arrays are (rows, N)."""

    def __init__(self, configs: Sequence[Optional[RealismConfig]],
                 vehicles: Sequence[VehicleParameters], free_flight: bool,
                 physics_step: float, imu_rate: Optional[float],
                 initial_orientations: np.ndarray,
                 vehicle_indices: Sequence[int]) -> None:
        n = len(vehicles)
        if len(configs) != n or len(vehicle_indices) != n:
            raise ValueError(f'realism: {len(configs)} configs and {len(vehicle_indices)} '
                             f'vehicle indices for {n} vehicles: must be one per vehicle')
        mode = 'free_flight' if free_flight else 'attitude'
        self.configs = tuple(c if c is not None and c.active else None for c in configs)
        for k, c in enumerate(self.configs):
            if c is not None:
                try:
                    c.check_plant_mode(mode)
                except ValueError as error:
                    raise type(error)(f'vehicle {k}: {error}') from None
        self.count = n
        self.free_flight = free_flight
        self.physics_step = physics_step
        self.vehicle_indices = tuple(int(i) for i in vehicle_indices)
        on = [c is not None for c in self.configs]
        self.active = np.array(on)
        self._build_faults()
        self._build_battery(vehicles)
        self._build_aerodynamics(vehicles)
        self._build_imu(imu_rate, initial_orientations)
        #: Per vehicle: whether its scalar plant uses the per-rotor derivative.
        self.per_rotor = self.faulty | (self.aerodynamic if free_flight else False)
        self.any_per_rotor = bool(self.per_rotor.any())
        self.all_per_rotor = bool(self.per_rotor.all())
        self.drag_force = np.zeros((3, n))

    # -- construction ------------------------------------------------------------------------
    def _build_faults(self) -> None:
        n, dt = self.count, self.physics_step
        # One schedule per distinct fault list (its scales are a function of the step only).
        shared: dict[tuple, FaultSchedule] = {}
        for c in self.configs:
            if c is not None and c.faults and c.faults not in shared:
                shared[c.faults] = FaultSchedule(c.faults, dt)
        self.schedules = [shared[c.faults] if c is not None and c.faults else None
                          for c in self.configs]
        self._schedule_columns = [(schedule, np.array([k for k, s in enumerate(self.schedules)
                                                       if s is schedule]))
                                  for schedule in shared.values()]
        self.faulty = np.array([s is not None for s in self.schedules])
        self.has_faults = bool(self.faulty.any())
        self.has_stuck = any(f.kind == 'stuck' for c in self.configs if c is not None
                             for f in c.faults)
        self._edges = sorted({e.step for s in self.schedules if s is not None
                              for e in s.events})
        self.torque_scale, self.thrust_scale, self.drag_scale = (np.ones((4, n))
                                                                 for _ in range(3))
        self._stuck = np.zeros((4, n), dtype=bool)
        self._stuck_voltage = np.full((4, n), math.nan)
        self._valid_until = -1

    def _build_battery(self, vehicles: Sequence[VehicleParameters]) -> None:
        n = self.count
        packs = [c.battery if c is not None and c.battery.enabled else None
                 for c in self.configs]
        self.battery = np.array([p is not None for p in packs])
        self.has_battery = bool(self.battery.any())
        self.voltage_min = _rows([v.motor.voltage_min for v in vehicles])
        self.back_emf = _rows([v.motor.back_emf_constant * v.motor.gear_ratio
                               for v in vehicles])
        self.resistance = _rows([v.motor.resistance for v in vehicles])
        #: Terminal voltage [V] of each pack after the last step (inf: no battery, no cap).
        self.battery_voltage = np.full(n, math.inf)
        self.soc = np.full(n, math.nan)
        self.battery_current = np.zeros(n)
        self.overloaded = np.zeros(n, dtype=bool)
        #: Steps at which the pack capped a motor (PlantRealism.limited_steps), per vehicle.
        self.limited_steps = np.zeros(n, dtype=np.int64)
        if not self.has_battery:
            return
        fallback = next(p for p in packs if p is not None)
        one = [p if p is not None else fallback for p in packs]
        self._all_battery = bool(self.battery.all())
        self._internal_resistance = _rows([p.internal_resistance for p in one])
        self._efficiency = _rows([p.efficiency for p in one])
        self._capacity = _rows([p.capacity for p in one])
        self._cells = _rows([p.cells for p in one])
        for k, p in enumerate(packs):
            if p is not None:
                self.soc[k] = p.initial_soc
                # Battery.__init__: the first voltage through np.interp, as the scalar pack.
                self.battery_voltage[k] = float(p.open_circuit_voltage(
                    np.full(1, p.initial_soc))[0])
        # One open-circuit table per group of vehicles sharing it (usually one group).
        groups: dict[tuple, list[int]] = {}
        for k, p in enumerate(packs):
            if p is not None:
                groups.setdefault((p.ocv_soc, p.ocv_cell_voltage), []).append(k)
        self._ocv_groups = []
        for (xs, ys), members in groups.items():
            slopes = [(ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) for j in range(len(xs) - 1)]
            index = np.array(members) if len(members) < n else None
            self._ocv_groups.append((index, np.array(xs), np.array(ys), np.array(slopes)))
        self._ocv = self._open_circuit_voltage(self.soc)  # at the present SoC (cached)

    def _build_aerodynamics(self, vehicles: Sequence[VehicleParameters]) -> None:
        n, dt = self.count, self.physics_step
        drags = [c.drag if c is not None and not c.drag.neutral else None for c in self.configs]
        self.aerodynamic = np.array([d is not None for d in drags])
        self.has_aerodynamics = bool(self.aerodynamic.any())
        self.wind_velocity = np.zeros((3, n))
        self.has_wind = False
        if not self.has_aerodynamics:
            return
        drag = [d if d is not None else DragParameters() for d in drags]
        self._cx, self._cy, self._cz = (_rows([d.body[i] for d in drag]) for i in range(3))
        self._kd, self._kz = (_rows([d.rotor[i] for d in drag]) for i in range(2))
        self._ox, self._oy, self._oz = (_rows([d.centre_of_pressure[i] for d in drag])
                                        for i in range(3))
        hubs = [rotor_positions(v.arm_length, d.rotor_height) for v, d in zip(vehicles, drag)]
        #: coordinate j of the four hubs, (4, N), as drag_wrench_scalar's plain floats.
        self._hubs = [np.array([[float(h[i][j]) for h in hubs] for i in range(4)])
                      for j in range(3)]
        # -- wind: one WindField per distinct wind config, over the generators of its vehicles
        # (its constructor draws each vehicle's stationary start from that vehicle's stream,
        # element-wise: the bits of a WindField of one), then each generator's next normals a
        # block at a time.
        groups: dict = {}
        generators: list = [None] * n
        for k, c in enumerate(self.configs):
            if drags[k] is not None and c is not None and c.wind.enabled:
                generators[k] = model_generator(c.seed, self.vehicle_indices[k], 'wind')
                groups.setdefault(c.wind, []).append(k)
        self.has_wind = bool(groups)
        if not self.has_wind:
            return
        #: per vehicle: (its group's WindField, its row there), or None
        fields: list = [None] * n
        for config, members in groups.items():
            field = WindField(config, dt, [generators[k] for k in members])
            for row, k in enumerate(members):
                fields[k] = (field, row)
        self.windy = np.array([f is not None for f in fields])
        self.turbulent = np.array([f is not None and f[0].turbulent for f in fields])
        # Still-air or gust-free vehicles: a constant wind (WindField.series' velocity).
        self._steady_wind = np.zeros((3, n))
        velocities = {id(field): field.velocity for field, _ in filter(None, fields)}
        for k, f in enumerate(fields):
            if f is not None:
                self._steady_wind[:, k] = velocities[id(f[0])][f[1]]
        self.wind_velocity = self._steady_wind.copy()
        self._has_gusts = bool(self.turbulent.any())
        if not self._has_gusts:
            return
        turbulent = [f if f is not None and f[0].turbulent else None for f in fields]
        template = next(f for f in turbulent if f is not None)[0]

        def per_vehicle(get) -> np.ndarray:  # one constant of each vehicle's WindField
            return _rows([get(f[0] if f is not None else template) for f in turbulent])

        # The attributes WindField._series_one reads (the tests compare with the scalar wind).
        self._phi = per_vehicle(lambda f: f._phi_u)
        self._noise_u = per_vehicle(lambda f: f._noise_u)
        self._gust_filters = []
        for name in ('_v', '_w'):
            s = [getattr(f[0] if f is not None else template, name) for f in turbulent]
            self._gust_filters.append({
                'f00': _rows([g.step_factor[0, 0] for g in s]),
                'f10': _rows([g.step_factor[1, 0] for g in s]),
                'f11': _rows([g.step_factor[1, 1] for g in s]),
                't00': _rows([g.transition[0, 0] for g in s]),
                't10': _rows([g.transition[1, 0] for g in s]),
                't11': _rows([g.transition[1, 1] for g in s]),
                'o0': _rows([g.output[0] for g in s]),
                'o1': _rows([g.output[1] for g in s])})
        self._mean = np.zeros((3, n))
        self._axes = np.zeros((3, 3, n))  # [i][j]: axes[i][j] of WindField (row i, column j)
        self._u, self._xv1, self._xv2, self._xw1, self._xw2 = (np.zeros(n) for _ in range(5))
        for k, f in enumerate(turbulent):
            if f is None:
                continue
            field, row = f
            self._mean[:, k] = field.mean
            self._axes[:, :, k] = field.axes
            self._u[k] = field._u[row]
            self._xv1[k], self._xv2[k] = field._xv[row]
            self._xw1[k], self._xw2[k] = field._xw[row]
        columns = np.flatnonzero(self.turbulent)
        self._wind_draws = _NormalBlocks([generators[k] for k in columns], columns,
                                         DRAWS_PER_STEP, n)

    def _build_imu(self, imu_rate: Optional[float], initial_orientations: np.ndarray) -> None:
        n, dt = self.count, self.physics_step
        pipelines = [c is not None and (c.imu.noisy or c.imu.delay > 0.0
                                        or c.orientation.estimator != 'exact')
                     for c in self.configs]
        self.imu_on = np.array(pipelines)
        self.has_imu = bool(self.imu_on.any())
        self.period_steps = 0
        self.delay_steps = 0
        self.line: Deque[BatchedMeasurement] = deque()
        self.measurement: Optional[BatchedMeasurement] = None
        if not self.has_imu:
            return
        timings = set()
        for k, c in enumerate(self.configs):
            if pipelines[k]:
                if imu_rate is None and c.imu.update_rate is None:
                    raise ValueError('realism.imu: the IMU rate is needed (the publish rate of '
                                     'the plant) to sample the IMU')
                timings.add(c.imu.timing(dt, c.imu.update_rate if imu_rate is None
                                         else imu_rate))
        if len(timings) > 1:
            raise ValueError(f'realism.imu: (sample period, delay) in physics steps '
                             f'{sorted(timings)}: the vehicles of one batch must share them '
                             '(one clock; fly other timings in another batch)')
        self.period_steps, self.delay_steps = timings.pop()
        if self.delay_steps and not self.imu_on.all():
            raise ValueError(f'realism.imu.delay = {self.delay_steps * dt:g} s on some '
                             'vehicles: every vehicle of the batch needs the same IMU delay '
                             '(give the others the delay too, or fly them in another batch)')
        self.sample_period = self.period_steps * dt
        self.white_sigma, self.walk_sigma, self.bias = (np.zeros((6, n)) for _ in range(3))
        # One ImuNoise per distinct IMU config over its vehicles' generators: it draws each
        # vehicle's turn-on bias from that vehicle's stream (element-wise, as alone).
        groups: dict = {}
        for k, c in enumerate(self.configs):
            if pipelines[k] and c.imu.noisy:
                groups.setdefault(c.imu, []).append(k)
        streams_of: dict[int, np.random.Generator] = {}
        for config, members in groups.items():
            streams = [model_generator(self.configs[k].seed, self.vehicle_indices[k], 'imu')
                       for k in members]
            noise = ImuNoise(config, self.sample_period, streams)
            self.white_sigma[:, members] = noise.white_sigma[:, None]
            self.walk_sigma[:, members] = noise.walk_sigma[:, None]
            self.bias[:, members] = noise.bias.T
            streams_of.update(zip(members, streams))
        noisy = sorted(streams_of)
        generators = [streams_of[k] for k in noisy]
        self.noisy = np.zeros(n, dtype=bool)
        self.noisy[noisy] = True
        self.any_noisy = bool(noisy)
        self._imu_draws = _NormalBlocks(generators, np.array(noisy, dtype=int), IMU_DRAWS, n)
        estimators: dict[OrientationConfig, list[int]] = {}
        for k, c in enumerate(self.configs):
            if pipelines[k] and c.orientation.estimator == 'mahony':
                estimators.setdefault(c.orientation, []).append(k)
        self._estimators = [
            (np.array(members), MahonyFilter(config, initial_orientations[:, members].T))
            for config, members in estimators.items()]
        self._last_sample: Optional[int] = None

    # -- per physics step ------------------------------------------------------------------
    def scales(self, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(torque, thrust, drag) factors (4, N) at ``step``, recomputed only at fault edges."""
        if self.has_faults and step > self._valid_until:
            for schedule, columns in self._schedule_columns:
                found = schedule.scales(step)
                self.torque_scale[:, columns] = found.torque[:, None]
                self.thrust_scale[:, columns] = found.thrust[:, None]
                self.drag_scale[:, columns] = found.drag[:, None]
                self._stuck[:, columns] = found.stuck[:, None]
            later = [edge for edge in self._edges if edge > step]
            self._valid_until = later[0] - 1 if later else math.inf  # type: ignore[assignment]
        return self.torque_scale, self.thrust_scale, self.drag_scale

    def applied_voltages(self, step: int, held: np.ndarray) -> np.ndarray:
        """Voltages (4, N) the motors get at ``step``: stuck motors hold theirs, packs cap all."""
        u = held
        if self.has_stuck:
            self.scales(step)
            stuck = self._stuck
            remembered = self._stuck_voltage
            self._stuck_voltage = np.where(stuck & np.isnan(remembered), u,
                                           np.where(stuck, remembered, math.nan))
            u = np.where(stuck, self._stuck_voltage, u)
        if self.has_battery:
            limit = np.maximum(self.battery_voltage, self.voltage_min)
            self.limited_steps += (u > limit).any(axis=0)
            u = np.minimum(u, limit)
        return u

    def aerodynamic_wrench(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Advance the wind one step; return the drag (force, torque) (3, N) in body axes.

        ``x`` is the state (rows, N) at the start of the step. As
        PlantRealism.aerodynamic_wrench: the air velocity ``R^T (v - wind)`` (on the test
        stand ``v = 0``), drag_wrench_scalar's operations, the force dropped on the stand.
        """
        if self.has_wind:
            if self._has_gusts:
                self._wind_step()
            wind = self.wind_velocity
            wx, wy, wz = wind[0], wind[1], wind[2]
        else:
            wx = wy = wz = 0.0
        qx, qy, qz, qw = x[0], x[1], x[2], x[3]
        p, q, r = x[4], x[5], x[6]
        if self.free_flight:
            rx, ry, rz = x[14] - wx, x[15] - wy, x[16] - wz
        else:
            rx, ry, rz = 0.0 - wx, 0.0 - wy, 0.0 - wz
        # rotation_matrix_from_quaternion, then air_i = R[0][i] rx + R[1][i] ry + R[2][i] rz
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_matrix_from_quaternion(
            qx, qy, qz, qw)
        vx = r00 * rx + r10 * ry + r20 * rz
        vy = r01 * rx + r11 * ry + r21 * rz
        vz = r02 * rx + r12 * ry + r22 * rz
        # drag_wrench_scalar, line by line
        speed = np.sqrt(vx * vx + vy * vy + vz * vz)
        minus = -speed
        b0, b1, b2 = minus * self._cx * vx, minus * self._cy * vy, minus * self._cz * vz
        fx, fy, fz = b0, b1, b2
        ox, oy, oz = self._ox, self._oy, self._oz
        tx = oy * b2 - oz * b1
        ty = oz * b0 - ox * b2
        tz = ox * b1 - oy * b0
        # the four hubs at once, (4, N) rows; the sums in hub order as the scalar loop
        hx, hy, hz = self._hubs
        lx = vx + q * hz - r * hy
        ly = vy + r * hx - p * hz
        lz = vz + p * hy - q * hx
        mw = -x[7:11]
        gx, gy, gz = mw * self._kd * lx, mw * self._kd * ly, mw * self._kz * lz
        hub_tx = hy * gz - hz * gy
        hub_ty = hz * gx - hx * gz
        hub_tz = hx * gy - hy * gx
        for i in range(4):
            fx = fx + gx[i]
            fy = fy + gy[i]
            fz = fz + gz[i]
            tx = tx + hub_tx[i]
            ty = ty + hub_ty[i]
            tz = tz + hub_tz[i]
        torque = np.stack([tx, ty, tz])
        if self.free_flight:
            force = np.stack([fx, fy, fz])
            force[:, ~self.aerodynamic] = 0.0
        else:
            force = np.zeros((3, self.count))
        torque[:, ~self.aerodynamic] = 0.0
        self.drag_force = force
        return force, torque

    def _wind_step(self) -> None:
        """WindField._series_one's step for every turbulent vehicle (element-wise)."""
        n0, n1, n2, n3, n4 = self._take_wind_normals()
        self._u = self._phi * self._u + self._noise_u * n0
        v, w = self._gust_filters
        xv1, xv2 = self._xv1, self._xv2
        self._xv1 = v['t00'] * xv1 + v['f00'] * n1
        self._xv2 = v['t10'] * xv1 + v['t11'] * xv2 + (v['f10'] * n1 + v['f11'] * n2)
        xw1, xw2 = self._xw1, self._xw2
        self._xw1 = w['t00'] * xw1 + w['f00'] * n3
        self._xw2 = w['t10'] * xw1 + w['t11'] * xw2 + (w['f10'] * n3 + w['f11'] * n4)
        g0 = self._u
        g1 = v['o0'] * self._xv1 + v['o1'] * self._xv2
        g2 = w['o0'] * self._xw1 + w['o1'] * self._xw2
        a, m = self._axes, self._mean
        gusty = m + g0 * a[:, 0] + g1 * a[:, 1] + g2 * a[:, 2]
        self.wind_velocity = np.where(self.turbulent, gusty, self._steady_wind)

    def _take_wind_normals(self) -> np.ndarray:
        return self._wind_draws.take()

    def draw_power(self, step: int, voltages: np.ndarray, speeds: np.ndarray) -> None:
        """Each pack delivers its motors' electrical power of the step (Battery.step_power_one)."""
        if not self.has_battery:
            return
        u = voltages
        # max(u (u - k_w r w) / R, 0) per motor, summed in motor order from 0.0
        term = np.maximum(u * (u - self.back_emf * speeds) / self.resistance, 0.0)
        if self.has_faults:  # a dead motor (open circuit) draws nothing
            term = np.where(self.torque_scale > 0.0, term, 0.0)
        power = term[0] + term[1] + term[2] + term[3]
        r = self._internal_resistance
        p = np.maximum(power, 0.0) / self._efficiency
        ocv = self._ocv  # the open-circuit voltage at the present SoC (computed last step)
        discriminant = ocv * ocv - 4.0 * r * p
        overloaded = discriminant < 0.0
        with np.errstate(divide='ignore', invalid='ignore'):
            current = np.where(p > 0.0, 2.0 * p / (ocv + np.sqrt(np.maximum(discriminant, 0.0))),
                               0.0)
            if overloaded.any():
                current = np.where(overloaded, ocv / (2.0 * r), current)
        soc = np.minimum(np.maximum(self.soc - current * self.physics_step
                                    / (3600.0 * self._capacity), 0.0), 1.0)
        self._ocv = self._open_circuit_voltage(soc)
        voltage = self._ocv - current * r
        if self._all_battery:
            self.soc, self.battery_current, self.battery_voltage = soc, current, voltage
            self.overloaded = overloaded
            return
        on = self.battery
        self.soc = np.where(on, soc, self.soc)
        self.battery_current = np.where(on, current, 0.0)
        self.battery_voltage = np.where(on, voltage, math.inf)
        self.overloaded = on & overloaded

    def _open_circuit_voltage(self, soc: np.ndarray) -> np.ndarray:
        """Battery._ocv_one for every pack: bisect, the segment's slope, cells x the line."""
        x = np.minimum(np.maximum(soc, 0.0), 1.0)
        out = np.full(self.count, math.nan)
        for index, xs, ys, slopes in self._ocv_groups:
            xi = x if index is None else x[index]
            j = np.minimum(np.maximum(np.searchsorted(xs, xi, side='right') - 1, 0),
                           xs.size - 2)
            cells = self._cells if index is None else self._cells[index]
            value = cells * (slopes[j] * (xi - xs[j]) + ys[j])
            if index is None:
                out = value
            else:
                out[index] = value
        return out

    # -- IMU ---------------------------------------------------------------------------------
    def is_sample_step(self, step: int) -> bool:
        """Whether the IMU samples at ``step``."""
        return self.has_imu and step % self.period_steps == 0

    def measure(self, step: int, orientation: np.ndarray, angular_velocity: np.ndarray,
                specific_force: np.ndarray, rotor_speeds: np.ndarray) -> None:
        """Take the sample of ``step`` from the truth (4, N), (3, N), (3, N), (4, N); queue it."""
        if self._last_sample is not None and step <= self._last_sample:
            raise ValueError(f'step = {step}: must be > the previous sample step '
                             f'{self._last_sample}')
        truth = np.concatenate([angular_velocity, specific_force])
        if self.any_noisy:
            draws = self._imu_draws.take()
            measured = (truth + self.bias) + self.white_sigma * draws[:6]
            self.bias = self.bias + self.walk_sigma * draws[6:]
            measured = np.where(self.noisy, measured, truth)
        else:
            measured = truth
        gyro, accel = measured[:3], measured[3:]
        estimate = orientation.copy()
        if self._estimators:
            dt = (0.0 if self._last_sample is None
                  else (step - self._last_sample) * self.physics_step)
            for members, estimator in self._estimators:
                q = estimator.update(gyro[:, members].T, accel[:, members].T, dt)
                estimate[:, members] = q.T
        self._last_sample = step
        self.line.append(BatchedMeasurement(step, round(step * self.physics_step * 1e9),
                                            estimate, gyro.copy(), accel.copy(), orientation,
                                            rotor_speeds))

    def release(self, step: int) -> list[BatchedMeasurement]:
        """Measurements whose delay has elapsed at ``step``, oldest first (kept: the last)."""
        due = []
        while self.line and self.line[0].step + self.delay_steps <= step:
            due.append(self.line.popleft())
        if due:
            self.measurement = due[-1]
        return due

    def steps_to_next_release(self, step: int) -> int:
        """Physics steps from ``step`` to the next release of a measurement (>= 1)."""
        period, delay = self.period_steps, self.delay_steps
        index = max(0, -(-(step + 1 - delay) // period))
        return index * period + delay - step
