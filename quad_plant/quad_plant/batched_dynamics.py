"""
The plant for N vehicles at once: one numpy array axis over vehicles (issue #15).

Same model as :class:`quad_plant.simulation.Simulation` with its default quaternion
attitude (``dynamics.LAYOUTS['quaternion']``), the motor of seed Eq. (2) and the hover b, d
of the vehicle's thrust model, written with the same floating-point operations in the same
order, element-wise only (no matmul or einsum, whose rounding may depend on the batch size).
So a batched vehicle and a scalar ``Simulation`` with the same parameters compute the same
IEEE operations; the plant part has no transcendental function (only +, -, *, /, sqrt), so
it is bit-identical to the scalar plant for the same voltages
(tests/integration/test_batched_core.py).

State layout: ``state[row, vehicle]``, rows as ``LAYOUTS['quaternion']`` (qx, qy, qz, qw,
p, q, r, w1..w4 and, in free flight, x, y, z, vx, vy, vz). Each vehicle has its own
parameters (inertia, arm, rotor inertia, motor constants, b, d, mass), initial attitude and
rates, and torque pulses; time is common (whole physics steps).

Free flight with ``thrust_model: bemt`` refreshes b and d from the inflow every step as the
scalar plant does (a vectorised Newton iteration, :class:`BatchedInflow`); there ``hypot``
and ``x ** 3`` may round differently from Python's, so that case agrees to rounding, not
bit for bit. Not covered: the Euler attitude model.

Realism (issue #14): ``realism=[RealismConfig or None per vehicle]`` and ``vehicle_indices``
give each vehicle the scalar plant's realism models with its own random streams
(quad_plant/realism/batched_plant_models.py): stuck motors and the battery cap on the applied
voltages, fault factors and the drag force through the per-rotor derivative of
realism/rotor_dynamics.py (written here with its operations and order), one wind step and the
drag of the step, the battery's draw, and the IMU samples (noise, Mahony, delay line) that
:meth:`BatchedSimulation.measured_state` hands the law. A vehicle with realism is the scalar
``Simulation(..., realism=config, vehicle_index=k)`` bit for bit except through the Mahony
filter (numpy on n rows; quad_plant/test/test_realism_batched.py).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from quad_msgs_util.attitude_math import quaternion_from_euler, rotation_matrix_from_quaternion
from quad_msgs_util.propeller_model import hover_coefficients, MIN_TIP_SPEED
from quad_msgs_util.vehicle_parameters import VehicleParameters
from quad_plant.disturbance import TorquePulse
from quad_plant.dynamics import LAYOUTS
from quad_plant.realism.batched_plant_models import BatchedMeasurement, BatchedPlantRealism
from quad_plant.realism.config import RealismConfig
from quad_plant.simulation import MODES, StepClock

LAYOUT = LAYOUTS['quaternion']


class BatchedVehicles:
    """Per-vehicle constants as (N,) arrays, each computed as the scalar core computes it."""

    def __init__(self, vehicles: Sequence[VehicleParameters]) -> None:
        if not vehicles:
            raise ValueError('vehicles: must be at least one vehicle')
        self.vehicles = tuple(vehicles)
        self.count = len(self.vehicles)

        def column(values: Sequence[float]) -> np.ndarray:
            return np.array([float(v) for v in values], dtype=np.float64)

        vs = self.vehicles
        self.ixx = column([v.inertia_xx for v in vs])
        self.iyy = column([v.inertia_yy for v in vs])
        self.izz = column([v.inertia_zz for v in vs])
        # Differences as dynamics.make_body_rates writes them inline: (iyy - izz) etc.
        self.iyy_izz = column([v.inertia_yy - v.inertia_zz for v in vs])
        self.izz_ixx = column([v.inertia_zz - v.inertia_xx for v in vs])
        self.ixx_iyy = column([v.inertia_xx - v.inertia_yy for v in vs])
        self.arm = column([v.arm_length for v in vs])
        self.jr = column([v.rotor_inertia for v in vs])
        self.mass = column([v.mass for v in vs])
        self.gravity = column([v.gravity for v in vs])
        self.b = column([v.thrust_coefficient for v in vs])
        self.d = column([v.drag_coefficient for v in vs])
        # arm * b is the first product of tau_x = arm * b * (s4 - s2): same rounding.
        self.arm_b = column([v.arm_length * v.thrust_coefficient for v in vs])
        motors = [v.motor for v in vs]
        self.electrical_gain = column([m.torque_constant / m.resistance for m in motors])
        self.back_emf = column([m.back_emf_constant * m.gear_ratio for m in motors])
        load_gain = [1.0 / (m.gearbox_efficiency * m.gear_ratio) for m in motors]
        self.load_gain = column(load_gain)
        # dl = d * load_gain, computed once per derivative call by the scalar core.
        self.drag_load = column([v.drag_coefficient * g for v, g in zip(vs, load_gain)])
        self.inverse_inertia = column([1.0 / (m.gear_ratio * m.reflected_inertia)
                                       for m in motors])
        self.voltage_min = column([m.voltage_min for m in motors])
        self.voltage_max = column([m.voltage_max for m in motors])
        self.hover_speed = column([v.hover_rotor_speed for v in vs])
        self.hover_voltage = column([v.motor.steady_voltage(v.hover_rotor_speed,
                                                            v.drag_coefficient) for v in vs])


def pulses_to_arrays(disturbances: Sequence[Sequence[TorquePulse]], count: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, end, torque) arrays (P, N), (P, N), (P, 3, N) of per-vehicle pulse lists."""
    if len(disturbances) != count:
        raise ValueError(f'disturbances: {len(disturbances)} pulse lists for {count} '
                         'vehicles: must be one list per vehicle')
    width = max((len(p) for p in disturbances), default=0)
    start = np.full((width, count), np.inf)
    end = np.full((width, count), np.inf)
    torque = np.zeros((width, 3, count))
    for n, pulses in enumerate(disturbances):
        for k, pulse in enumerate(pulses):
            if not isinstance(pulse, TorquePulse):
                raise ValueError(f'disturbances[{n}][{k}]: must be a TorquePulse')
            start[k, n] = pulse.start
            end[k, n] = pulse.start + pulse.duration
            torque[k, :, n] = pulse.torque
    return start, end, torque


def euler_from_quaternions(quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return roll, pitch, yaw (N,) of quaternions (4, N) (attitude.euler_from_quaternion)."""
    x, y, z, w = quaternion
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = 2.0 * (w * y - z * x)
    pitch = np.arcsin(np.minimum(np.maximum(sin_pitch, -1.0), 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


class BatchedInflow:
    """
    propeller_model.rotor_factors for N vehicles: BET + Glauert momentum theory by Newton.

    Each vehicle iterates until its own step is below 1e-15 (the scalar loop's break), at
    most 50 times; below a tip speed of MIN_TIP_SPEED the hover coefficients are used.
    """

    def __init__(self, vehicles: Sequence[VehicleParameters]) -> None:
        def column(values: Sequence[float]) -> np.ndarray:
            return np.array([float(v) for v in values], dtype=np.float64)

        rotors = [v.rotor for v in vehicles]
        self.bemt = np.array([v.thrust_model == 'bemt' for v in vehicles])
        self.radius = column([r.radius for r in rotors])
        self.sa = column([r.solidity * r.lift_slope for r in rotors])
        self.pitch_root = column([r.pitch_root for r in rotors])
        self.twist = column([r.twist for r in rotors])
        self.drag_term = column([r.profile_drag for r in rotors])
        self.lift_slope = column([r.lift_slope for r in rotors])
        # RotorGeometry.thrust_factor: c_t * air_density * disc_area * radius ** 2, in order
        self.density = column([r.air_density for r in rotors])
        self.area = column([r.disc_area for r in rotors])
        self.radius2 = column([r.radius ** 2 for r in rotors])
        self.radius3 = column([r.radius ** 3 for r in rotors])
        hover = [hover_coefficients(r) for r in rotors]
        self.hover_ct = column([h[0] for h in hover])
        self.hover_cq = column([h[1] for h in hover])

    def factors(self, rotor_speed: np.ndarray, inplane_speed: np.ndarray,
                axial_speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(b, d) of every vehicle (rotor_factors)."""
        tip = rotor_speed * self.radius
        slow = tip < MIN_TIP_SPEED
        safe_tip = np.where(slow, 1.0, tip)
        advance = inplane_speed / safe_tip
        climb = axial_speed / safe_tip
        mu2 = advance * advance
        sa, pitch, twist = self.sa, self.pitch_root, self.twist
        a = sa * (pitch * (1.0 / 6.0 + mu2 / 4.0) - twist / 8.0 * (1.0 + mu2))
        b = sa / 4.0
        windmill = a - b * climb <= 0.0
        inflow = np.where(windmill, climb,
                          np.maximum(climb, 0.0) + np.sqrt(np.maximum(a, 1e-12) / 2.0))
        active = np.flatnonzero(~windmill & ~slow)
        for _ in range(50):
            if not active.size:
                break
            lam, m2, aa, bb, cl = inflow[active], mu2[active], a[active], b[active], \
                climb[active]
            root = np.sqrt(m2 + lam * lam)
            thrust = aa - bb * lam
            residual = lam - cl - thrust / (2.0 * root)
            slope = 1.0 + bb / (2.0 * root) + thrust * lam / (2.0 * root ** 3)
            step = residual / slope
            inflow[active] = lam - step
            active = active[~(np.abs(step) < 1e-15)]
        c_t = sa * (pitch * (1.0 / 6.0 + mu2 / 4.0) - twist / 8.0 * (1.0 + mu2) - inflow / 4.0)
        c_q = sa * (self.drag_term * (1.0 + mu2) / (8.0 * self.lift_slope)
                    + inflow * (pitch / 6.0 - twist / 8.0 - inflow / 4.0))
        c_t = np.where(slow, self.hover_ct, np.maximum(c_t, 0.0))
        c_q = np.where(slow, self.hover_cq, c_q)
        return (c_t * self.density * self.area * self.radius2,
                c_q * self.density * self.area * self.radius3)


class BatchedSimulation(StepClock):
    """N quadrotor plants advanced together by fixed RK4 steps, zero-order hold on voltages."""

    def __init__(self, vehicles: Sequence[VehicleParameters], mode: str = 'attitude',
                 physics_step: float = 1e-3,
                 initial_attitudes: Optional[Sequence[Sequence[float]]] = None,
                 initial_rates: Optional[Sequence[Sequence[float]]] = None,
                 initial_positions: Optional[Sequence[Sequence[float]]] = None,
                 disturbances: Optional[Sequence[Sequence[TorquePulse]]] = None,
                 realism: Optional[Sequence[Optional[RealismConfig]]] = None,
                 imu_rate: Optional[float] = None,
                 vehicle_indices: Optional[Sequence[int]] = None) -> None:
        """
        Build N plants at rest at their hover speeds.

        ``realism`` (one config or None per vehicle; None: all off, the plant of the paper)
        adds Simulation's realism models; ``imu_rate`` [Hz] is the IMU's sample rate (the
        control rate), ``vehicle_indices`` pick each vehicle's random streams (default 0..N-1;
        the scalar run of vehicle k is ``Simulation(..., vehicle_index=vehicle_indices[k])``).
        """
        if mode not in MODES:
            raise ValueError(f'mode = {mode!r}: must be one of {", ".join(MODES)}')
        if not (math.isfinite(physics_step) and 0.0 < physics_step <= 0.01):
            raise ValueError(f'physics_step = {physics_step}: must be in (0, 0.01] s')
        self.params = params = BatchedVehicles(vehicles)
        n = params.count
        self.count = n
        self.mode = mode
        self.free_flight = mode == 'free_flight'
        # Only blade element momentum theory makes b and d depend on the inflow.
        self._inflow = None
        if self.free_flight and any(v.thrust_model == 'bemt' for v in params.vehicles):
            self._inflow = BatchedInflow(params.vehicles)
        self.physics_step = physics_step
        rows = LAYOUT.size(self.free_flight)
        state = np.zeros((rows, n))
        for name, values in (('initial_attitudes', initial_attitudes),
                             ('initial_rates', initial_rates),
                             ('initial_positions', initial_positions)):
            if values is not None and (len(values) != n or any(
                    len(v) != 3 or not all(math.isfinite(float(x)) for x in v)
                    for v in values)):
                raise ValueError(f'{name}: must be {n} rows of 3 finite numbers')
        for k in range(n):
            attitude = initial_attitudes[k] if initial_attitudes is not None else (0.0,) * 3
            state[0:4, k] = quaternion_from_euler(*(float(a) for a in attitude))
            if initial_rates is not None:
                state[4:7, k] = [float(v) for v in initial_rates[k]]
            if self.free_flight and initial_positions is not None:
                state[11:14, k] = [float(v) for v in initial_positions[k]]
        state[7:11] = params.hover_speed
        self.state = state
        self.voltages = np.tile(params.hover_voltage, (4, 1))
        self.steps = 0
        start, end, torque = pulses_to_arrays(disturbances or [()] * n, n)
        self._pulse_start, self._pulse_end, self._pulse_torque = start, end, torque
        self.disturbance = np.zeros((3, n))
        self._pulses = start.shape[0] > 0
        self._k = [np.empty((rows, n)) for _ in range(4)]
        self._probe = np.empty((rows, n))
        self._t1, self._t2, self._t3, self._jo = (np.empty(n) for _ in range(4))
        self._s, self._m4 = np.empty((4, n)), np.empty((4, n))
        self._torque_input = self.disturbance  # the body torque the derivative adds
        self._add_torque = self._pulses
        #: The realism models of the batch (None: off for every vehicle).
        self.realism: Optional[BatchedPlantRealism] = None
        if realism is not None:
            configs = list(realism)
            if len(configs) != n:
                raise ValueError(f'realism: {len(configs)} configs for {n} vehicles: must be '
                                 'one (or None) per vehicle')
            indices = list(range(n)) if vehicle_indices is None else list(vehicle_indices)
            if len(indices) != n or any(not isinstance(i, (int, np.integer)) or i < 0
                                        for i in indices):
                raise ValueError(f'vehicle_indices: must be {n} integers >= 0')
            if any(c is not None and c.active for c in configs):
                self.realism = BatchedPlantRealism(configs, params.vehicles, self.free_flight,
                                                   physics_step, imu_rate, state[0:4].copy(),
                                                   indices)
                self._alternative = np.empty((rows, n))
                if self.realism.has_faults:
                    self.realism.scales(0)
                if self.realism.is_sample_step(0):
                    self._measure()

    @property
    def quaternions(self) -> np.ndarray:
        """Return the attitude quaternion rows x, y, z, w: shape (4, N), a view of the state."""
        return self.state[0:4]

    @property
    def rates(self) -> np.ndarray:
        """Return the body rate rows p, q, r [rad/s]: shape (3, N), a view of the state."""
        return self.state[4:7]

    @property
    def rotor_speeds(self) -> np.ndarray:
        """Return the propeller speeds (4, N) [rad/s] (a view of the state)."""
        return self.state[7:11]

    def euler_angles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return roll, pitch, yaw, shape (N,) each, as the scalar Simulation does."""
        return euler_from_quaternions(self.state[0:4])

    def _derivative(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        """
        dynamics._make_quaternion_derivative for every vehicle, same operation order.

        Written with ``out=`` buffers (no temporaries): each line names the scalar
        expression it evaluates. Adding a zero disturbance is skipped (x + 0.0 == x for
        every value these sums take: none of them can be -0.0).
        """
        c = self.params
        mul, add, sub = np.multiply, np.add, np.subtract
        t1, t2, t3 = self._t1, self._t2, self._t3
        qx, qy, qz, qw, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
        # 0.5 * (qw * p + qy * r - qz * q), and the three others
        for row, (a, b, e, f, g, h, sign) in enumerate((
                (qw, p, qy, r, qz, q, 0.5), (qw, q, qz, p, qx, r, 0.5),
                (qw, r, qx, q, qy, p, 0.5))):
            o = out[row]
            mul(a, b, out=o)
            mul(e, f, out=t1)
            o += t1
            mul(g, h, out=t1)
            o -= t1
            o *= sign
        o = out[3]  # -0.5 * (qx * p + qy * q + qz * r)
        mul(qx, p, out=o)
        mul(qy, q, out=t1)
        o += t1
        mul(qz, r, out=t1)
        o += t1
        o *= -0.5
        w = x[7:11]
        s = self._s
        mul(w, w, out=s)
        dw = out[7:11]
        m4 = self._m4
        # (electrical_gain * (u - back_emf * w) - dl * s) * inverse_inertia
        mul(c.back_emf, w, out=dw)
        sub(u, dw, out=dw)
        dw *= c.electrical_gain
        mul(c.drag_load, s, out=m4)
        dw -= m4
        dw *= c.inverse_inertia
        w1, w2, w3, w4 = w[0], w[1], w[2], w[3]
        s1, s2, s3, s4 = s[0], s[1], s[2], s[3]
        jo = self._jo  # jr * (w2 + w4 - w1 - w3)
        add(w2, w4, out=jo)
        jo -= w1
        jo -= w3
        jo *= c.jr
        pulses = self._add_torque
        dist = self._torque_input
        # out[4] = ((iyy - izz) * q * r + jr * omega * q + arm * b * (s4 - s2) + dist) / ixx
        o = out[4]
        mul(c.iyy_izz, q, out=o)
        o *= r
        mul(jo, q, out=t1)
        o += t1
        sub(s4, s2, out=t1)
        t1 *= c.arm_b
        if pulses:
            t1 += dist[0]
        o += t1
        o /= c.ixx
        # out[5] = ((izz - ixx) * p * r - jr * omega * p + arm * b * (s3 - s1) + dist) / iyy
        o = out[5]
        mul(c.izz_ixx, p, out=o)
        o *= r
        mul(jo, p, out=t1)
        o -= t1
        sub(s3, s1, out=t1)
        t1 *= c.arm_b
        if pulses:
            t1 += dist[1]
        o += t1
        o /= c.iyy
        # tau_z = d * (s2 + s4 - s1 - s3) - jr * (dw1 - dw2 + dw3 - dw4) + dist
        add(s2, s4, out=t1)
        t1 -= s1
        t1 -= s3
        t1 *= c.d
        sub(dw[0], dw[1], out=t2)
        t2 += dw[2]
        t2 -= dw[3]
        t2 *= c.jr
        t1 -= t2
        if pulses:
            t1 += dist[2]
        # out[6] = ((ixx - iyy) * p * q + tau_z) / izz
        o = out[6]
        mul(c.ixx_iyy, p, out=o)
        o *= q
        o += t1
        o /= c.izz
        if self.free_flight:
            # b * (w1*w1 + w2*w2 + w3*w3 + w4*w4) / mass
            add(s1, s2, out=t3)
            t3 += s3
            t3 += s4
            t3 *= c.b
            t3 /= c.mass
            out[11:14] = x[14:17]
            o = out[14]  # 2.0 * (qx * qz + qw * qy) * specific_thrust
            mul(qx, qz, out=o)
            mul(qw, qy, out=t1)
            o += t1
            o *= 2.0
            o *= t3
            o = out[15]  # 2.0 * (qy * qz - qw * qx) * specific_thrust
            mul(qy, qz, out=o)
            mul(qw, qx, out=t1)
            o -= t1
            o *= 2.0
            o *= t3
            o = out[16]  # (1.0 - 2.0 * (qx * qx + qy * qy)) * specific_thrust - gravity
            mul(qx, qx, out=o)
            mul(qy, qy, out=t1)
            o += t1
            o *= 2.0
            sub(1.0, o, out=o)
            o *= t3
            o -= c.gravity
        return out

    def advance(self, voltages: np.ndarray, duration: float) -> None:
        """Hold ``voltages`` (4, N) [V] for ``duration`` seconds."""
        self.advance_steps(voltages, self.steps_for(duration))

    def advance_steps(self, voltages: np.ndarray, count: int) -> None:
        """Hold ``voltages`` (4, N) for ``count`` physics steps (as Simulation.advance_steps)."""
        volts = np.asarray(voltages, dtype=np.float64)
        if volts.shape != (4, self.count) or not np.isfinite(volts).all():
            raise ValueError(f'voltages: shape {volts.shape}: must be (4, {self.count}) '
                             'finite numbers')
        c = self.params
        held = np.minimum(np.maximum(volts, c.voltage_min), c.voltage_max)
        self.voltages = held
        if self.realism is not None:
            self._advance_with_realism(held, count)
            return
        derivative = self._derivative
        pulses = self._pulse_start.shape[0] > 0
        self._add_torque = pulses
        for _ in range(count):
            if self._inflow is not None:
                self._update_rotor_factors()
            if pulses:
                self._update_disturbance(self.time)
                self._torque_input = self.disturbance
            self.state = self._rk4_step(derivative, held)
            self.steps += 1

    def _rk4_step(self, derivative, held: np.ndarray) -> np.ndarray:
        """One RK4 step of ``derivative`` with ``held`` voltages, floor and renormalisation."""
        dt = self.physics_step
        half = 0.5 * dt
        sixth = dt / 6.0
        k1, k2, k3, k4 = self._k
        probe = self._probe
        x = self.state
        derivative(x, held, k1)
        np.multiply(k1, half, out=probe)
        probe += x
        derivative(probe, held, k2)
        np.multiply(k2, half, out=probe)
        probe += x
        derivative(probe, held, k3)
        np.multiply(k3, dt, out=probe)
        probe += x
        derivative(probe, held, k4)
        # x + sixth * (a + 2.0 * (b + c) + e), in that order.
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= sixth
        state = x + k2
        rotors = state[7:11]
        # if w < 0.0: w = 0.0 (np.maximum keeps -0.0 and NaN as that test does)
        np.maximum(rotors, 0.0, out=rotors)
        # normalized_quaternion: x / sqrt(x*x + y*y + z*z + w*w), ...
        norm, t1 = self._t2, self._t1
        np.multiply(state[0], state[0], out=norm)
        for row in (1, 2, 3):
            np.multiply(state[row], state[row], out=t1)
            norm += t1
        np.sqrt(norm, out=norm)
        state[0:4] /= norm
        return state

    # -- realism (quad_plant.realism.batched_plant_models) -----------------------------------
    def _advance_with_realism(self, held: np.ndarray, count: int) -> None:
        """
        :meth:`advance_steps` with the realism models: Simulation._advance_with_realism.

        Per step: applied voltages (stuck motors, battery cap), fault factors, one wind step
        and the drag of that instant (held over the step), the RK4 step (the per-rotor
        derivative for the vehicles whose scalar plant uses it), the battery's draw, and the
        IMU sample when one falls due.
        """
        models = self.realism
        assert models is not None
        if not models.any_per_rotor:
            derivative = self._derivative
        elif models.all_per_rotor:
            derivative = self._rotor_derivative
        else:
            derivative = self._mixed_derivative
        pulses = self._pulse_start.shape[0] > 0
        aerodynamic = models.has_aerodynamics
        # The scalar derivative adds its torque argument always; adding a zero (no pulse, no
        # drag) changes nothing, so it is skipped as in the plant without realism.
        self._add_torque = pulses or aerodynamic
        for _ in range(count):
            step = self.steps
            if self._inflow is not None:
                self._update_rotor_factors()
            if pulses:
                self._update_disturbance(self.time)
            voltages = models.applied_voltages(step, held)
            if models.has_faults:
                models.scales(step)
            if models.any_per_rotor:
                self._rotor_constants()
            x = self.state
            torque = self.disturbance
            if aerodynamic:
                _, drag_torque = models.aerodynamic_wrench(x)
                torque = np.where(models.aerodynamic, torque + drag_torque, torque)
            self._torque_input = torque
            speeds = x[7:11]  # a view of the state before the step (a new array follows)
            state = self._rk4_step(derivative, voltages)
            models.draw_power(step, voltages, speeds)
            self.state = state
            self.steps += 1
            self.voltages = voltages
            if models.is_sample_step(self.steps):
                self._measure()

    def _mixed_derivative(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Evaluate the healthy derivative, and the per-rotor one for the vehicles using it."""
        self._derivative(x, u, out)
        other = self._rotor_derivative(x, u, self._alternative)
        np.copyto(out, other, where=self.realism.per_rotor)  # type: ignore[union-attr]
        return out

    def _rotor_derivative(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        """
        realism/rotor_dynamics.make_realistic_derivative for every vehicle, same order.

        Per-rotor torque, thrust and drag factors (4, N) of the faults in force and the drag
        force held over the step; the voltages are within the motor's range already (held,
        stuck or capped), so its clamp is the identity and is left out.
        """
        c = self.params
        qx, qy, qz, qw, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
        out[0] = 0.5 * (qw * p + qy * r - qz * q)
        out[1] = 0.5 * (qw * q + qz * p - qx * r)
        out[2] = 0.5 * (qw * r + qx * q - qy * p)
        out[3] = -0.5 * (qx * p + qy * q + qz * r)
        w = x[7:11]
        square = w * w
        # (s_i k_t/R (u - k_w w) - d_i load_gain w^2) / (r J), s_i k_t/R and d_i load_gain
        # computed once per step (_rotor_constants: the same products)
        dw = out[7:11]
        np.multiply(c.back_emf, w, out=dw)
        np.subtract(u, dw, out=dw)
        dw *= self._rotor_gain
        dw -= self._rotor_drag_load * square
        dw *= c.inverse_inertia
        thrust = self._rotor_thrust * square
        drag = self._rotor_drag * square
        w1, w2, w3, w4 = w[0], w[1], w[2], w[3]
        omega_residual = w2 + w4 - w1 - w3
        dist = self._torque_input
        tau_x = c.arm * (thrust[3] - thrust[1]) + dist[0]
        tau_y = c.arm * (thrust[2] - thrust[0]) + dist[1]
        tau_z = (drag[1] + drag[3] - drag[0] - drag[2]
                 - c.jr * (dw[0] - dw[1] + dw[2] - dw[3]) + dist[2])
        out[4] = (c.iyy_izz * q * r + c.jr * omega_residual * q + tau_x) / c.ixx
        out[5] = (c.izz_ixx * p * r - c.jr * omega_residual * p + tau_y) / c.iyy
        out[6] = (c.ixx_iyy * p * q + tau_z) / c.izz
        if not self.free_flight:
            return out
        force = self.realism.drag_force  # type: ignore[union-attr]
        fx, fy = force[0] / c.mass, force[1] / c.mass
        fz = (thrust[0] + thrust[1] + thrust[2] + thrust[3] + force[2]) / c.mass
        out[11:14] = x[14:17]
        # R(q) (fx, fy, fz): body force and thrust in the world frame.
        out[14] = ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
                   + 2.0 * (qx * qz + qw * qy) * fz)
        out[15] = (2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
                   + 2.0 * (qy * qz - qw * qx) * fz)
        out[16] = (2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
                   + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz - c.gravity)
        return out

    def _rotor_constants(self) -> None:
        """Per-rotor products of the step: s_i k_t/R, d_i = d q_i, d_i load_gain, b t_i."""
        c = self.params
        models = self.realism
        assert models is not None
        self._rotor_gain = models.torque_scale * c.electrical_gain
        self._rotor_drag = c.d * models.drag_scale
        self._rotor_drag_load = self._rotor_drag * c.load_gain
        self._rotor_thrust = c.b * models.thrust_scale

    def _measure(self) -> None:
        """Take the IMU sample of the current step from the truth now (Simulation's snapshot)."""
        assert self.realism is not None
        self.realism.measure(self.steps, self.state[0:4].copy(), self.state[4:7].copy(),
                             self.specific_force(), self.state[7:11].copy())

    @property
    def sensor_delay_line(self) -> bool:
        """Whether the law sees the realism IMU's measurements (noise, estimate, delay)."""
        return self.realism is not None and self.realism.has_imu

    def measured_state(self) -> tuple[int, np.ndarray, np.ndarray]:
        """
        (stamp [ns], quaternions (4, N), body rates (3, N)) the law sees now.

        Without the realism IMU the truth now (``time_ns``, the state's rows). With it the
        last measurement out of the delay line, stamped with its measurement time, as the
        scalar loop's ``take_due_states()[-1]``.
        """
        if not self.sensor_delay_line:
            return self.time_ns, self.state[0:4], self.state[4:7]
        models = self.realism
        assert models is not None
        models.release(self.steps)
        if models.measurement is None:
            raise ValueError(f'measured_state at step {self.steps}: no IMU sample is out of '
                             f'the delay line yet (the first leaves at step '
                             f'{models.delay_steps}; see measured_updates)')
        m = models.measurement
        return m.time_ns, m.orientation, m.angular_velocity

    def measured_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """
        (quaternions (4, N), rotor speeds (4, N)): the truth at the measured state's instant.

        What the scalar plant's measured PlantState keeps besides the IMU fields (its roll,
        pitch, yaw and rotor speeds: the attitude and rotor_speeds topics); the truth now
        without the realism IMU.
        """
        if not self.sensor_delay_line:
            return self.state[0:4], self.state[7:11]
        self.measured_state()
        m = self.realism.measurement  # type: ignore[union-attr]
        return m.true_orientation, m.rotor_speeds  # type: ignore[union-attr]

    def take_due_measurements(self) -> list[BatchedMeasurement]:
        """IMU samples of all vehicles whose delay has elapsed now, oldest first."""
        assert self.realism is not None
        return self.realism.release(self.steps)

    def steps_to_next_measurement(self) -> int:
        """Physics steps until the next IMU sample leaves the delay line (>= 1)."""
        assert self.realism is not None
        return self.realism.steps_to_next_release(self.steps)

    def measured_updates(self, duration: float) -> int:
        """
        Start a closed-loop run of ``duration`` on the measured states; return its updates.

        run_closed_loop's rule with the realism IMU: the plant holds the hover voltages until
        the first sample leaves the delay line, then the law answers each release (one per
        sample period) until ``duration`` after the start.
        """
        assert self.realism is not None and self.realism.has_imu
        end = self.steps + self.steps_for(duration)
        self.realism.release(self.steps)
        if self.realism.measurement is None:
            hold = self.realism.steps_to_next_release(self.steps)
            self.advance_steps(np.tile(self.params.hover_voltage, (4, 1)), hold)
        period = self.realism.period_steps
        return max(0, -(-(end - self.steps) // period))

    def _update_rotor_factors(self) -> None:
        """Simulation._update_rotor_factors: b, d from the inflow, held for one step."""
        c = self.params
        x = self.state
        qx, qy, qz, qw = x[0], x[1], x[2], x[3]
        vx, vy, vz = x[14], x[15], x[16]
        # R^T v with R = rotation_matrix_from_quaternion (column i of R dotted with v)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_matrix_from_quaternion(
            qx, qy, qz, qw)
        body0 = r00 * vx + r10 * vy + r20 * vz
        body1 = r01 * vx + r11 * vy + r21 * vz
        body2 = r02 * vx + r12 * vy + r22 * vz
        w = x[7:11]
        mean_speed = (w[0] + w[1] + w[2] + w[3]) / 4.0
        b, d = self._inflow.factors(mean_speed, np.hypot(body0, body1), body2)
        bemt = self._inflow.bemt
        c.b = np.where(bemt, b, c.b)
        c.d = np.where(bemt, d, c.d)
        c.arm_b = c.arm * c.b
        c.drag_load = c.d * c.load_gain

    def _update_disturbance(self, time: float) -> None:
        """Sum of the pulses active at ``time``, in list order (DisturbanceSchedule)."""
        active = (self._pulse_start <= time) & (time < self._pulse_end)
        total = np.zeros((3, self.count))
        for k in range(active.shape[0]):
            total += np.where(active[k], self._pulse_torque[k], 0.0)
        self.disturbance = total

    def specific_force(self) -> np.ndarray:
        """Return the accelerometer reading (3, N), as Simulation.snapshot().specific_force."""
        c = self.params
        qx, qy, qz, qw = self.state[0:4]
        if self.free_flight:
            w = self.state[7:11]
            thrust = c.b * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3])
            healthy = np.stack([np.zeros(self.count), np.zeros(self.count), thrust / c.mass])
            models = self.realism
            if models is None or not models.any_per_rotor:
                return healthy
            # Simulation.snapshot with the per-rotor derivative: sum(s w w) of the last
            # step's thrust factors, and the drag force held over it.
            scale = models.thrust_scale
            thrust = c.b * ((scale[0] * w[0]) * w[0] + (scale[1] * w[1]) * w[1]
                            + (scale[2] * w[2]) * w[2] + (scale[3] * w[3]) * w[3])
            force = models.drag_force
            rotor = np.stack([force[0] / c.mass, force[1] / c.mass,
                              (thrust + force[2]) / c.mass])
            return np.where(models.per_rotor, rotor, healthy)
        row = (2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx),
               1.0 - 2.0 * (qx * qx + qy * qy))
        return np.stack([row[0] * c.gravity, row[1] * c.gravity, row[2] * c.gravity])
