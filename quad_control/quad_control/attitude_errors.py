"""
The state error x = (e, e_dot) of an attitude law, per axis, from a state and a reference.

The LQR law (its state vector) and the fuzzy Lyapunov law (the paper's partial model, angle
rate = body rate) use the same error: roll, pitch and wrapped yaw minus the reference, and
body rates minus the reference rates.
"""

from __future__ import annotations

from quad_control.measured_state import AttitudeState
from quad_control.reference import AttitudeReference
from quad_msgs_util.attitude_math import wrap_angle

Triple = tuple[float, float, float]


def angle_and_rate_errors(state: AttitudeState,
                          reference: AttitudeReference) -> tuple[Triple, Triple]:
    """Return the angle errors (yaw wrapped) and the rate errors (body rate = angle rate)."""
    e = (state.roll - reference.roll, state.pitch - reference.pitch,
         wrap_angle(state.yaw - reference.yaw))
    e_dot = (state.p - reference.roll_rate, state.q - reference.pitch_rate,
             state.r - reference.yaw_rate)
    return e, e_dot
