"""
Fuzzy-Lyapunov attitude law (seed section 3.2): one Mamdani system per axis.

Uses only the partial knowledge the paper allows: the angular accelerations are
proportional to U1, U2 and -U3, and the angle rates equal the body rates
(x2' = x1, x4' = x3, x6' = x5). Inputs per axis are the tracking error
e = angle - reference and its rate e_dot = body rate - reference rate; the rule
base is written so that V = (e^2 + e_dot^2) / 2 decreases (Eqs. 8-9).
"""

from __future__ import annotations

from typing import Mapping, Optional

from quad_control.attitude_errors import angle_and_rate_errors
from quad_control.fuzzy import FuzzySystem, load_fuzzy_controller_file
from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.vehicle_parameters import VehicleParameters


class FuzzyLyapunovLaw:
    """Body torques from three fuzzy systems (roll, pitch, yaw)."""

    name = 'fuzzy'
    lyapunov_layout = 'per_axis'
    #: takes no body-rate setpoints (rate_setpoint): its law is built on the attitude error
    supports_body_rates = False

    def __init__(self, vehicle: VehicleParameters,
                 systems: Optional[Mapping[str, FuzzySystem]] = None,
                 fuzzy_file: Optional[str] = None) -> None:
        if systems is None:
            if fuzzy_file is None:
                from quad_control.fuzzy import default_fuzzy_file
                fuzzy_file = default_fuzzy_file()
            systems = load_fuzzy_controller_file(fuzzy_file)
        self.vehicle = vehicle
        self.roll_system = systems['roll']
        self.pitch_system = systems['pitch']
        self.yaw_system = systems['yaw']
        self.no_rule_fired = 0

    def reset(self) -> None:
        """Stateless: nothing to reset on a switch to this law."""

    #: (e, e_dot) per axis with the paper's partial model (angle rate = body rate).
    errors = staticmethod(angle_and_rate_errors)

    def inputs(self, state: AttitudeState,
               reference: AttitudeReference) -> tuple[float, float, float]:
        """Return the paper's U1 [N], U2 [N], U3 [N m]."""
        (ex, ey, ez), (dx, dy, dz) = self.errors(state, reference)
        return (self.roll_system.evaluate(ex, dx), self.pitch_system.evaluate(ey, dy),
                self.yaw_system.evaluate(ez, dz))

    def torques(self, state: AttitudeState,
                reference: AttitudeReference) -> tuple[float, float, float]:
        """Body torques [N m]: tau = (l U1, l U2, -U3)."""
        u1, u2, u3 = self.inputs(state, reference)
        arm = self.vehicle.arm_length
        return arm * u1, arm * u2, -u3

    def lyapunov(self, state: AttitudeState,
                 reference: AttitudeReference) -> tuple[float, float, float]:
        """Per-axis V = (e^2 + e_dot^2) / 2 of Eq. (8)."""
        e, e_dot = self.errors(state, reference)
        return tuple(0.5 * (a * a + b * b) for a, b in zip(e, e_dot))  # type: ignore
