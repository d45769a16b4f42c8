"""ISE, IAE and ITAE: closed forms, and their one definition in the analysis and comparison."""

import math
from pathlib import Path

import numpy as np
import pytest
from quad_msgs_util.analysis.bag_series import BagSeries, Series
from quad_msgs_util.analysis.comparison import comparison_rows
from quad_msgs_util.analysis.error_integrals import error_integrals, integrate_error
from quad_msgs_util.analysis.report import analyze_series, flatten

# Fine grids: the trapezoidal rule's error is O(dt^2), ~1e-9 here.
T = np.linspace(0.0, 40.0, 400_001)


def test_exponential_error_closed_forms():
    """E = e^-t: ISE 1/2, IAE 1, ITAE = integral t e^-t = 1."""
    ise, iae, itae = integrate_error(T, np.exp(-T))
    assert ise == pytest.approx(0.5, abs=1e-8)
    assert iae == pytest.approx(1.0, abs=1e-8)
    assert itae == pytest.approx(1.0, abs=1e-8)


def test_first_order_step_response():
    """Y = 1 - e^(-2t) to a unit step: e = e^(-2t), ISE 1/4, IAE 1/2, ITAE 1/4."""
    found = error_integrals(T, 1.0 - np.exp(-2.0 * T), T, np.ones_like(T), axis='roll')
    assert found.axis == 'roll' and found.samples == len(T)
    assert (found.ise, found.iae, found.itae) == pytest.approx((0.25, 0.5, 0.25), abs=1e-8)


def test_time_weight_starts_at_t_start():
    """ITAE of e^-(t-5) from t_start = 5 is 1, as from 0 for e^-t; samples before are out."""
    t = np.linspace(0.0, 45.0, 450_001)
    e = np.where(t >= 5.0, np.exp(-(t - 5.0)), 7.0)
    ise, iae, itae = integrate_error(t, e, t_start=5.0)
    assert (ise, iae, itae) == pytest.approx((0.5, 1.0, 1.0), abs=1e-8)


def test_sign_of_error_and_yaw_wrap():
    """A constant error of -0.1 rad over 2 s: IAE 0.2, ISE 0.02; yaw wraps across pi."""
    t = np.linspace(0.0, 2.0, 2001)
    found = error_integrals(t, np.full_like(t, 0.1), t, np.zeros_like(t))
    assert found.iae == pytest.approx(0.2, rel=1e-12)
    assert found.ise == pytest.approx(0.02, rel=1e-12)
    assert found.itae == pytest.approx(0.1 * 2.0 ** 2 / 2, rel=1e-12)
    y = np.full_like(t, math.pi - 0.05)
    wrapped = error_integrals(t, y, t, np.full_like(t, -math.pi + 0.05), wrap=True)
    assert wrapped.iae == pytest.approx(0.2, rel=1e-9)  # 0.1 rad, not 2 pi - 0.1


def test_no_data_gives_none():
    """No reference or a single sample: nothing to integrate."""
    t = np.linspace(0.0, 1.0, 11)
    assert error_integrals(t, t, np.array([]), np.array([])) is None
    assert error_integrals(t[:1], t[:1], t, t) is None


def _bag(t, y, r, torque):
    def series(topic, msgtype, data):
        return Series('/' + topic, msgtype, t, t, data)
    force = np.zeros((len(t), 3))
    return BagSeries([Path('run')], '/', {
        'attitude': series('attitude', 'geometry_msgs/msg/Vector3Stamped', {'value': y}),
        'attitude_reference': series('attitude_reference', 'geometry_msgs/msg/Vector3Stamped',
                                     {'value': r}),
        'control_effort': series('control_effort', 'geometry_msgs/msg/WrenchStamped',
                                 {'force': force, 'torque': torque})}, [])


def test_analysis_and_comparison_use_the_one_definition():
    """analyze_series reports errors.<axis>.ise/iae/itae and the comparison shows them."""
    t = np.linspace(0.0, 10.0, 5001)
    r = np.zeros((len(t), 3))
    r[:, 0] = 0.3
    y = np.zeros((len(t), 3))
    y[:, 0] = 0.3 * (1.0 - np.exp(-2.0 * t))
    torque = np.zeros((len(t), 3))
    torque[::2, 2] = 0.01  # a yaw torque flipping at every sample: chattering 0.01 * rate
    metrics = analyze_series(_bag(t, y, r, torque), mode='step')
    direct = error_integrals(t, y[:, 0], t, r[:, 0])
    flat = flatten(metrics)
    assert flat['errors.roll.ise'] == direct.ise
    assert flat['errors.roll.itae'] == direct.itae
    assert flat['errors.roll.ise'] == pytest.approx(0.09 / 4, rel=1e-4)
    rows = {row['key']: row for row in comparison_rows({'a': metrics}, {'a': 'none'})}
    assert rows['errors.roll.ise']['values']['a'] == direct.ise
    assert rows['errors.roll.itae']['values']['a'] == direct.itae
    chatter = rows['effort.tau_z.total_variation_rate']['values']['a']
    assert chatter == pytest.approx(0.01 * 5000 / 10.0, rel=1e-3)
