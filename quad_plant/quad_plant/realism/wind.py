"""
Wind: a mean wind plus Dryden turbulence (MIL-F-8785C low-altitude model), and the drag model.

Turbulence (MIL-F-8785C 3.7.2 / MIL-HDBK-1797 low altitude, h < 1000 ft; the form RotorPy's
``rotorpy/wind/dryden_winds.py`` uses, after github.com/goromal/wind-dynamics). With h in feet
(clamped to >= 10 ft, below which the standard gives no lengths) and W20 the mean wind at 20 ft:

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2                     [ft -> m]
    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
    Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
    Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2
    (Phi_w as Phi_v with L_w, sigma_w)

one-sided in w [rad/s] (each integrates to sigma^2 over [0, inf)); MIL-HDBK-1797 writes the same
spectra with L_v = L_u / 2 and L_w = h / 2 and 2 L in the formulas. u is along the mean wind,
v across it (horizontal), w up. V is the speed at which the frozen turbulence passes the
vehicle (Taylor's hypothesis): for a vehicle holding position, the mean wind at its altitude,
never less than ``airspeed_floor`` (the spectra are singular at V = 0). The mean wind at
altitude follows the standard's logarithmic profile W(h) = W20 ln(h / 0.15 ft) / ln(20 / 0.15).

Shaping filters, exactly discretised (not RotorPy's bilinear transform driven by uniform noise):
u is the Ornstein-Uhlenbeck process ``x+ = phi x + sigma sqrt(1 - phi^2) n``, phi = exp(-V dt / L);
v and w are the two-state realisation of ``H(s) = sigma sqrt(L / (pi V)) (1 + sqrt(3) L s / V) /
(1 + L s / V)^2`` driven by white noise of intensity pi, advanced by its exact transition
matrix and the exact covariance of the noise it integrates over a step. So the samples have
exactly the continuous process's autocorrelation at every lag, whatever the step; the filters
start in their stationary distribution (no transient).

Drag (RotorPy's ``Multirotor`` aerodynamic model, ``rotorpy/vehicles/multirotor.py``): with
``v`` the body's velocity relative to the air in body axes and ``w`` the body rates,

    body (parasitic) drag   D = -|v| diag(c_Dx, c_Dy, c_Dz) v        at the centre of pressure
    rotor drag (H force)    H_i = -w_i diag(k_d, k_d, k_z) (v + w x r_i)   at rotor hub r_i

force = D + sum H_i, torque = r_cp x D + sum r_i x H_i, with hubs r_i = (l, 0, h), (0, -l, h),
(-l, 0, h), (0, l, h) ("+" layout, h = rotor_height above the centre of mass). On the test stand
the stand takes the force and only the torque acts. All coefficients default to zero.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np

from quad_plant.realism.checks import (boolean, finite_number, known_keys, mapping,
                                       RealismConfigError, vector)
from quad_plant.realism.streams import model_generator

KEY = 'realism.wind'
FOOT = 0.3048
MIN_ALTITUDE_FT = 10.0
MAX_ALTITUDE_M = 1000.0 * FOOT
ROUGHNESS_FT = 0.15          # MIL-F-8785C 3.7.2.1, category C flight phases
#: Normals each vehicle draws per step: u (1), v (2), w (2).
DRAWS_PER_STEP = 5


@dataclass(frozen=True)
class WindConfig:
    """Mean wind and Dryden gusts; ``enabled: false`` (the default) means still air."""

    enabled: bool = False
    speed_20ft: float = 0.0        # m/s, W20: mean wind 20 ft (6.1 m) above ground
    direction: float = 0.0         # rad, where the wind blows to, ENU, from +x (east) to +y
    altitude: float = 2.0          # m above ground
    gusts: bool = True             # Dryden turbulence on top of the mean wind
    airspeed_floor: float = 1.0    # m/s, least V in the Dryden filters

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        boolean(f'{KEY}.enabled', self.enabled)
        finite_number(f'{KEY}.speed_20ft', self.speed_20ft, 0.0, 60.0)
        finite_number(f'{KEY}.direction', self.direction, -2.0 * math.pi, 2.0 * math.pi)
        finite_number(f'{KEY}.altitude', self.altitude, 0.0, MAX_ALTITUDE_M, strictly_above=True)
        boolean(f'{KEY}.gusts', self.gusts)
        finite_number(f'{KEY}.airspeed_floor', self.airspeed_floor, 0.0, strictly_above=True)

    @classmethod
    def from_mapping(cls, data: Any, key: str = KEY) -> 'WindConfig':
        """Parse the ``realism.wind`` mapping (missing keys take the defaults)."""
        data = mapping(key, data)
        known_keys(key, data, ('enabled', 'speed_20ft', 'direction', 'altitude', 'gusts',
                               'airspeed_floor'))
        return cls(**dict(data))


@dataclass(frozen=True)
class DrydenParameters:
    """Turbulence scales of the low-altitude model at one altitude (SI units)."""

    mean_speed: float
    airspeed: float
    lengths: tuple[float, float, float]      # L_u, L_v, L_w [m]
    sigmas: tuple[float, float, float]       # sigma_u, sigma_v, sigma_w [m/s]


def dryden_parameters(config: WindConfig) -> DrydenParameters:
    """Lengths, intensities and mean wind of MIL-F-8785C's low-altitude model."""
    h = max(config.altitude / FOOT, MIN_ALTITUDE_FT)
    factor = 0.177 + 0.000823 * h
    length_uv = h / factor ** 1.2 * FOOT
    sigma_w = 0.1 * config.speed_20ft
    sigma_uv = sigma_w / factor ** 0.4
    mean = config.speed_20ft * math.log(h / ROUGHNESS_FT) / math.log(20.0 / ROUGHNESS_FT)
    return DrydenParameters(mean_speed=mean, airspeed=max(mean, config.airspeed_floor),
                            lengths=(length_uv, length_uv, h * FOOT),
                            sigmas=(sigma_uv, sigma_uv, sigma_w))


def dryden_psd(frequency: Any, sigma: float, length: float, airspeed: float,
               component: str) -> np.ndarray:
    """One-sided Dryden PSD [(m/s)^2/Hz] at ``frequency`` [Hz]; integrates to sigma^2."""
    x = 2.0 * math.pi * np.asarray(frequency, dtype=float) * length / airspeed
    if component == 'u':
        return sigma * sigma * (4.0 * length / airspeed) / (1.0 + x * x)
    if component in ('v', 'w'):
        return sigma * sigma * (2.0 * length / airspeed) * (1.0 + 3.0 * x * x) \
            / (1.0 + x * x) ** 2
    raise ValueError(f'component = {component!r}: must be u, v or w')


def sampled_dryden_psd(frequency: Any, sigma: float, length: float, airspeed: float,
                       component: str, sample_rate: float, folds: int = 2000) -> np.ndarray:
    """PSD of the process sampled at ``sample_rate``: the spectrum folded into [0, fs/2]."""
    f = np.asarray(frequency, dtype=float)
    total = dryden_psd(f, sigma, length, airspeed, component)
    for k in range(1, folds + 1):
        total = total + dryden_psd(k * sample_rate - f, sigma, length, airspeed, component) \
            + dryden_psd(k * sample_rate + f, sigma, length, airspeed, component)
    return total


def _moments(x: float) -> tuple[float, float, float]:
    """g_n(x) = integral_0^1 u^n exp(-x u) du for n = 0, 1, 2, accurate for every x >= 0."""
    if x < 0.5:
        terms = [(-x) ** k / math.factorial(k) for k in range(25)]
        g0, g1, g2 = (sum(t / (n + k + 1) for k, t in enumerate(terms)) for n in range(3))
        return g0, g1, g2
    e = math.exp(-x)
    return ((1.0 - e) / x, (1.0 - e * (1.0 + x)) / x ** 2,
            (2.0 - e * (x * x + 2.0 * x + 2.0)) / x ** 3)


class _SecondOrderGust:
    """Exact discretisation of the Dryden v/w filter for one set of (sigma, L, V, dt)."""

    def __init__(self, sigma: float, length: float, airspeed: float, dt: float) -> None:
        a = airspeed / length
        k = sigma * math.sqrt(length / (math.pi * airspeed))
        self.output = np.array([math.sqrt(3.0) * k * a, k * a * a * (1.0 - math.sqrt(3.0))])
        decay = math.exp(-a * dt)
        self.transition = decay * np.array([[1.0, 0.0], [dt, 1.0]])
        g0, g1, g2 = _moments(2.0 * a * dt)
        q = math.pi
        step = q * np.array([[dt * g0, dt ** 2 * g1], [dt ** 2 * g1, dt ** 3 * g2]])
        self.step_factor = np.linalg.cholesky(step)
        b = 2.0 * a
        stationary = q * np.array([[1.0 / b, 1.0 / b ** 2], [1.0 / b ** 2, 2.0 / b ** 3]])
        self.stationary_factor = np.linalg.cholesky(stationary)

    # Element-wise (no matmul) so that every vehicle of a batch gets the bits it gets alone.
    @staticmethod
    def correlate(factor: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Return ``normals @ factor.T`` for a lower-triangular 2x2 ``factor``, per row."""
        n1, n2 = normals[:, 0], normals[:, 1]
        return np.stack([factor[0, 0] * n1, factor[1, 0] * n1 + factor[1, 1] * n2], axis=1)

    def propagate(self, state: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Advance the (n, 2) states one step with (n, 2) standard normals."""
        t = self.transition
        x1, x2 = state[:, 0], state[:, 1]
        noise = self.correlate(self.step_factor, normals)
        return np.stack([t[0, 0] * x1 + noise[:, 0],
                         t[1, 0] * x1 + t[1, 1] * x2 + noise[:, 1]], axis=1)

    def measure(self, state: np.ndarray) -> np.ndarray:
        """Gust velocity (n,) of the (n, 2) states."""
        return self.output[0] * state[:, 0] + self.output[1] * state[:, 1]


class WindField:
    """
    Mean wind plus Dryden gusts for n vehicles (leading axis), one generator each.

    :meth:`step` advances one physics step and returns the wind velocity in world ENU (n, 3);
    the simulation calls it once per physics step, before the RK4 step, and holds the wind
    over that step (as it holds a disturbance pulse).
    """

    def __init__(self, config: WindConfig, physics_step: float,
                 generators: Sequence[np.random.Generator]) -> None:
        finite_number('physics_step', physics_step, 0.0, strictly_above=True)
        self.config = config
        self.physics_step = physics_step
        self._generators = list(generators)
        self.vehicles = len(self._generators)
        self.parameters = dryden_parameters(config)
        p = self.parameters
        c, s = math.cos(config.direction), math.sin(config.direction)
        #: Columns: unit vectors of u (along the mean wind), v (across), w (up), in ENU.
        self.axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.mean = (p.mean_speed * self.axes[:, 0]) if config.enabled else np.zeros(3)
        self.turbulent = config.enabled and config.gusts and config.speed_20ft > 0.0
        self.gust = np.zeros((self.vehicles, 3))
        if not self.turbulent:
            return
        lu, lv, lw = p.lengths
        su, sv, sw = p.sigmas
        self._phi_u = math.exp(-p.airspeed * physics_step / lu)
        self._noise_u = su * math.sqrt(-math.expm1(-2.0 * p.airspeed * physics_step / lu))
        self._sigma_u = su
        self._v = _SecondOrderGust(sv, lv, p.airspeed, physics_step)
        self._w = _SecondOrderGust(sw, lw, p.airspeed, physics_step)
        start = np.stack([g.standard_normal(DRAWS_PER_STEP) for g in self._generators])
        self._u = su * start[:, 0]
        self._xv = self._v.correlate(self._v.stationary_factor, start[:, 1:3])
        self._xw = self._w.correlate(self._w.stationary_factor, start[:, 3:5])
        self.gust = self._gust_components()

    @classmethod
    def single(cls, config: WindConfig, physics_step: float, seed: int,
               vehicle_index: int = 0) -> 'WindField':
        """Wind of one vehicle, drawing what row ``vehicle_index`` of a batch would draw."""
        return cls(config, physics_step, [model_generator(seed, vehicle_index, 'wind')])

    def _gust_components(self) -> np.ndarray:
        return np.stack([self._u, self._v.measure(self._xv), self._w.measure(self._xw)], axis=1)

    @property
    def velocity(self) -> np.ndarray:
        """Return the wind velocity now, world ENU (n, 3) [m/s]."""
        # Written out, not as a matrix product: BLAS may round a batch of n differently from
        # a batch of 1, and a vehicle must get the same bits alone and in a batch.
        g, axes = self.gust, self.axes
        return self.mean + g[:, 0:1] * axes[:, 0] + g[:, 1:2] * axes[:, 1] \
            + g[:, 2:3] * axes[:, 2]

    def _advance(self, draws: np.ndarray) -> None:
        self._u = self._phi_u * self._u + self._noise_u * draws[:, 0]
        self._xv = self._v.propagate(self._xv, draws[:, 1:3])
        self._xw = self._w.propagate(self._xw, draws[:, 3:5])
        self.gust = self._gust_components()

    def step(self) -> np.ndarray:
        """Advance one physics step; return the wind velocity in world ENU (n, 3)."""
        if self.turbulent:
            self._advance(np.stack([g.standard_normal(DRAWS_PER_STEP)
                                    for g in self._generators]))
        return self.velocity

    def step_one(self) -> tuple[float, float, float]:
        """Scalar form of :meth:`step` for a field made by :meth:`single`."""
        v = self.step()[0]
        return float(v[0]), float(v[1]), float(v[2])

    def series(self, steps: int) -> np.ndarray:
        """Wind of ``steps`` successive steps (steps, n, 3), the same numbers as :meth:`step`."""
        out = np.empty((steps, self.vehicles, 3))
        if not self.turbulent:
            out[:] = self.velocity
            return out
        if self.vehicles == 1:
            out[:, 0, :] = self._series_one(steps)
            return out
        blocks = np.stack([g.standard_normal((steps, DRAWS_PER_STEP))
                           for g in self._generators], axis=1)
        for k in range(steps):
            self._advance(blocks[k])
            out[k] = self.velocity
        return out

    def _series_one(self, steps: int) -> np.ndarray:
        """
        :meth:`series` of one vehicle in plain floats: the same operations in the same order.

        numpy on arrays of one costs a microsecond per operation; the plant draws its wind
        1000 steps at a time through this (a test checks it equals :meth:`step`, bit for bit).
        """
        draws = self._generators[0].standard_normal((steps, DRAWS_PER_STEP)).tolist()
        phi, noise_u = self._phi_u, self._noise_u
        v, w = self._v, self._w
        (v00, _), (v10, v11) = v.step_factor.tolist()
        (w00, _), (w10, w11) = w.step_factor.tolist()
        (vt00, _), (vt10, vt11) = v.transition.tolist()
        (wt00, _), (wt10, wt11) = w.transition.tolist()
        vo0, vo1 = v.output.tolist()
        wo0, wo1 = w.output.tolist()
        mean = self.mean.tolist()
        axes = self.axes.tolist()
        a0, a1, a2 = ([row[j] for row in axes] for j in range(3))
        u = float(self._u[0])
        xv1, xv2 = self._xv[0].tolist()
        xw1, xw2 = self._xw[0].tolist()
        out = []
        for n0, n1, n2, n3, n4 in draws:
            u = phi * u + noise_u * n0
            xv1, xv2 = vt00 * xv1 + v00 * n1, vt10 * xv1 + vt11 * xv2 + (v10 * n1 + v11 * n2)
            xw1, xw2 = wt00 * xw1 + w00 * n3, wt10 * xw1 + wt11 * xw2 + (w10 * n3 + w11 * n4)
            g0, g1, g2 = u, vo0 * xv1 + vo1 * xv2, wo0 * xw1 + wo1 * xw2
            out.append([mean[i] + g0 * a0[i] + g1 * a1[i] + g2 * a2[i] for i in range(3)])
        self._u = np.array([u])
        self._xv = np.array([[xv1, xv2]])
        self._xw = np.array([[xw1, xw2]])
        self.gust = self._gust_components()
        return np.array(out)


@dataclass(frozen=True)
class DragParameters:
    """Drag coefficients (scenario ``realism.drag``, plant ``realism.drag.*``); zero = no drag."""

    body: tuple[float, float, float] = (0.0, 0.0, 0.0)     # c_Dx, c_Dy, c_Dz [N/(m/s)^2]
    rotor: tuple[float, float] = (0.0, 0.0)                # k_d, k_z [N/((rad/s)(m/s))]
    rotor_height: float = 0.0                               # m, hub plane above the CoM
    centre_of_pressure: tuple[float, float, float] = (0.0, 0.0, 0.0)   # m, body FLU

    def __post_init__(self) -> None:
        """Check every field (one-line error naming the key)."""
        object.__setattr__(self, 'body', vector('realism.drag.body', self.body, 3, 0.0))
        object.__setattr__(self, 'rotor', vector('realism.drag.rotor', self.rotor, 2, 0.0))
        finite_number('realism.drag.rotor_height', self.rotor_height, -1.0, 1.0)
        object.__setattr__(self, 'centre_of_pressure',
                           vector('realism.drag.centre_of_pressure', self.centre_of_pressure, 3))

    @classmethod
    def from_mapping(cls, data: Any, key: str = 'realism.drag') -> 'DragParameters':
        """Parse a ``realism.drag`` mapping (missing keys: zero)."""
        data = mapping(key, data)
        known_keys(key, data, ('body', 'rotor', 'rotor_height', 'centre_of_pressure'))
        try:
            return cls(**dict(data))
        except TypeError as error:  # pragma: no cover - known_keys rejects unknown names
            raise RealismConfigError(f'{key}: {error}') from None

    @property
    def neutral(self) -> bool:
        """Whether every coefficient is zero (no force, no torque)."""
        return not any(self.body) and not any(self.rotor)


def rotor_positions(arm: float, height: float = 0.0) -> np.ndarray:
    """Hub positions (4, 3) in body FLU: front, right, rear, left."""
    return np.array([[arm, 0.0, height], [0.0, -arm, height],
                     [-arm, 0.0, height], [0.0, arm, height]])


def drag_wrench(drag: DragParameters, arm: float, air_velocity: Any, body_rates: Any,
                rotor_speeds: Any) -> tuple[np.ndarray, np.ndarray]:
    """
    Aerodynamic (force, torque) in body FLU, each (n, 3), for n vehicles.

    ``air_velocity`` (n, 3): the body's velocity relative to the air, in body axes,
    ``R^T (v - wind)`` (on the test stand ``-R^T wind``); ``body_rates`` (n, 3) [rad/s];
    ``rotor_speeds`` (n, 4) [rad/s].
    """
    v = np.asarray(air_velocity, dtype=float)
    rates = np.asarray(body_rates, dtype=float)
    speeds = np.asarray(rotor_speeds, dtype=float)
    c = np.asarray(drag.body)
    body = -np.linalg.norm(v, axis=-1, keepdims=True) * c * v
    hubs = rotor_positions(arm, drag.rotor_height)
    k = np.array([drag.rotor[0], drag.rotor[0], drag.rotor[1]])
    local = v[:, None, :] + np.cross(rates[:, None, :], hubs[None, :, :])
    rotor = -speeds[:, :, None] * k * local
    force = body + rotor.sum(axis=1)
    torque = np.cross(np.asarray(drag.centre_of_pressure), body) \
        + np.cross(hubs[None, :, :], rotor).sum(axis=1)
    return force, torque


def drag_wrench_one(drag: DragParameters, arm: float, air_velocity: Sequence[float],
                    body_rates: Sequence[float], rotor_speeds: Sequence[float]
                    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Scalar form of :func:`drag_wrench`."""
    force, torque = drag_wrench(drag, arm, [list(air_velocity)], [list(body_rates)],
                                [list(rotor_speeds)])
    return tuple(map(float, force[0])), tuple(map(float, torque[0]))


def stand_torque(drag: DragParameters, arm: float, wind_body: Any, body_rates: Any,
                 rotor_speeds: Any) -> np.ndarray:
    """Torque (n, 3) on a vehicle held at its centre (the stand takes the force)."""
    return drag_wrench(drag, arm, -np.asarray(wind_body, dtype=float), body_rates,
                       rotor_speeds)[1]
