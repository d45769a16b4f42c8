"""
Propeller thrust and torque by blade element momentum theory (seed Eq. 3).

Blade element theory gives the thrust and torque coefficients for a given
inflow; momentum theory closes the loop by giving the induced inflow for a
given thrust. The two are solved together by a damped fixed-point iteration.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math

#: Below this tip speed [m/s] the advance and inflow ratios are meaningless
#: (they divide by the rotor speed); hover coefficients are used instead.
MIN_TIP_SPEED = 1.0


@dataclass(frozen=True)
class RotorGeometry:
    """Blade geometry and air density of one propeller."""

    blades: int
    radius: float
    chord: float
    pitch_root: float
    twist: float
    lift_slope: float
    profile_drag: float
    air_density: float

    @property
    def solidity(self) -> float:
        """Blade area over disc area, sigma = N c / (pi R)."""
        return self.blades * self.chord / (math.pi * self.radius)

    @property
    def disc_area(self) -> float:
        """Rotor disc area pi R^2 [m^2]."""
        return math.pi * self.radius * self.radius

    def thrust_factor(self, thrust_coefficient: float) -> float:
        """Map C_T to b [N s^2] such that T = b omega^2."""
        return thrust_coefficient * self.air_density * self.disc_area * self.radius ** 2

    def torque_factor(self, torque_coefficient: float) -> float:
        """Map C_Q to d [N m s^2] such that Q = d omega^2."""
        return torque_coefficient * self.air_density * self.disc_area * self.radius ** 3


def blade_element_coefficients(rotor: RotorGeometry, advance_ratio: float,
                               inflow_ratio: float) -> tuple[float, float]:
    """Return (C_T, C_Q) of seed Eq. (3) for a given advance and total inflow ratio."""
    mu2 = advance_ratio * advance_ratio
    sa = rotor.solidity * rotor.lift_slope
    c_t = sa * (rotor.pitch_root * (1.0 / 6.0 + mu2 / 4.0)
                - rotor.twist / 8.0 * (1.0 + mu2) - inflow_ratio / 4.0)
    c_q = sa * (rotor.profile_drag * (1.0 + mu2) / (8.0 * rotor.lift_slope)
                + inflow_ratio * (rotor.pitch_root / 6.0 - rotor.twist / 8.0
                                  - inflow_ratio / 4.0))
    return c_t, c_q


def solve_inflow(rotor: RotorGeometry, advance_ratio: float = 0.0,
                 climb_ratio: float = 0.0) -> tuple[float, float, float]:
    """
    Solve BET and momentum theory together: return (C_T, C_Q, inflow ratio).

    Momentum theory (Glauert): lambda = lambda_c + C_T / (2 sqrt(mu^2 + lambda^2)),
    with Eq. (3) giving C_T = A - B lambda; Newton's method on the residual
    converges in a handful of iterations. A rotor that would produce negative
    thrust (strong climb, windmill state) is clamped to zero thrust, which
    momentum theory cannot describe anyway.
    """
    mu2 = advance_ratio * advance_ratio
    sa = rotor.solidity * rotor.lift_slope
    a = sa * (rotor.pitch_root * (1.0 / 6.0 + mu2 / 4.0) - rotor.twist / 8.0 * (1.0 + mu2))
    b = sa / 4.0
    if a - b * climb_ratio <= 0.0:
        inflow = climb_ratio
    else:
        inflow = max(climb_ratio, 0.0) + math.sqrt(max(a, 1e-12) / 2.0)
        for _ in range(50):
            root = math.sqrt(mu2 + inflow * inflow)
            thrust = a - b * inflow
            residual = inflow - climb_ratio - thrust / (2.0 * root)
            slope = 1.0 + b / (2.0 * root) + thrust * inflow / (2.0 * root ** 3)
            step = residual / slope
            inflow -= step
            if abs(step) < 1e-15:
                break
    c_t, c_q = blade_element_coefficients(rotor, advance_ratio, inflow)
    return max(c_t, 0.0), c_q, inflow


@lru_cache(maxsize=64)
def hover_coefficients(rotor: RotorGeometry) -> tuple[float, float, float]:
    """(C_T, C_Q, lambda) in hover; cached because vehicles ask for it often."""
    return solve_inflow(rotor, 0.0, 0.0)


def rotor_factors(rotor: RotorGeometry, rotor_speed: float, inplane_speed: float,
                  axial_speed: float) -> tuple[float, float]:
    """
    Return (b, d) for a rotor at ``rotor_speed`` moving through still air.

    ``inplane_speed`` is the speed in the rotor plane and ``axial_speed`` the
    climb speed along the rotor axis, both in m/s.
    """
    tip_speed = rotor_speed * rotor.radius
    if tip_speed < MIN_TIP_SPEED:
        c_t, c_q, _ = hover_coefficients(rotor)
    else:
        c_t, c_q, _ = solve_inflow(rotor, inplane_speed / tip_speed, axial_speed / tip_speed)
    return rotor.thrust_factor(c_t), rotor.torque_factor(c_q)
