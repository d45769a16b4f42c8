"""Step-at-start detection and regulation metrics of the bag analysis, on closed forms."""

import math

import numpy as np
import pytest

from quad_msgs_util.analysis.regulation_metrics import regulation_metrics
from quad_msgs_util.analysis.step_metrics import initial_step, step_metrics


def _second_order(t, zeta, target):
    """Unit-frequency second-order step response from rest to ``target``."""
    wd = math.sqrt(1 - zeta ** 2)
    return target * (1 - np.exp(-zeta * t) * (np.cos(wd * t) + zeta / wd * np.sin(wd * t)))


def test_a_reference_set_before_the_first_state_is_a_step_at_the_start():
    """A constant reference the response starts away from is measured as a step."""
    t = np.arange(0.0, 30.0, 0.002)
    zeta = 0.5
    y = _second_order(t, zeta, 0.35)
    r = np.full_like(t, 0.35)
    start = initial_step(t, y, t, r)
    assert start is not None and start.t == 0.0 and start.before == 0.0 and start.after == 0.35
    (metrics,) = step_metrics(t, y, t, r, axis='roll')
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert metrics.overshoot_pct == pytest.approx(expected, abs=0.05)


def test_no_step_when_the_response_starts_on_the_reference():
    """A response already at its reference has no start step."""
    t = np.arange(0.0, 1.0, 0.01)
    assert initial_step(t, np.zeros_like(t), t, np.zeros_like(t)) is None


def test_regulation_metrics_of_a_decaying_pulse_response():
    """Peak error, its time and the recovery into 10 % of the peak match the closed form."""
    t = np.arange(0.0, 20.0, 0.001)
    y = np.where(t >= 5.0, 0.2 * (t - 5.0) * np.exp(-(t - 5.0)), 0.0)
    held = regulation_metrics(t, y, t, np.zeros_like(t), axis='roll')
    assert held.peak_time == pytest.approx(6.0, abs=2e-3)
    assert held.peak_error == pytest.approx(-0.2 * math.exp(-1.0), rel=1e-5)
    # 0.2 s e^-s = 0.1 * 0.2 e^-1 after the peak: solve for s numerically.
    s = np.linspace(1.0, 10.0, 900001)
    crossing = s[np.argmax(s * np.exp(-s) < 0.1 * math.exp(-1.0))]
    assert held.recovery_time == pytest.approx(crossing - 1.0, abs=2e-3)
    assert abs(held.final_error) < 1e-5
