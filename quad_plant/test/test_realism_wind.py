"""Dryden turbulence and the drag model (quad_plant.realism.wind)."""

import math

import numpy as np
import pytest
from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.streams import model_generators
from quad_plant.realism.wind import (drag_wrench, drag_wrench_one, DragParameters,
                                     dryden_parameters, dryden_psd, sampled_dryden_psd,
                                     stand_torque, WindConfig, WindField)
from scipy.integrate import quad
from scipy.signal import welch

GUSTY = WindConfig(enabled=True, speed_20ft=8.0, altitude=2.0)


def test_low_altitude_scales_follow_mil_f_8785c():
    p = dryden_parameters(WindConfig(enabled=True, speed_20ft=10.0, altitude=100 * 0.3048))
    h = 100.0
    assert p.lengths[2] == pytest.approx(h * 0.3048)
    assert p.lengths[0] == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert p.sigmas[2] == pytest.approx(1.0)
    assert p.sigmas[0] == pytest.approx(1.0 / (0.177 + 0.000823 * h) ** 0.4)
    assert p.mean_speed == pytest.approx(10.0 * math.log(h / 0.15) / math.log(20.0 / 0.15))
    # Below 10 ft the standard gives no lengths: the 10 ft values are used.
    assert dryden_parameters(WindConfig(altitude=0.5)).lengths[2] == pytest.approx(3.048)


@pytest.mark.parametrize('component', ['u', 'v', 'w'])
def test_analytic_psd_integrates_to_sigma_squared(component):
    total, _ = quad(lambda f: dryden_psd(f, 1.3, 20.0, 5.0, component), 0.0, np.inf,
                    limit=200)
    assert total == pytest.approx(1.3 ** 2, rel=1e-6)


def test_gust_psd_matches_the_dryden_psd():
    """
    Welch estimate of the generated gusts vs the sampled analytic Dryden PSD, per band.

    10 Hz, 2^15 steps (55 min) of 4 vehicles; Welch with 1024-sample Hann segments, 50 %
    overlap: 63 segments per vehicle, K = 252 in all, so one bin scatters by about
    sqrt(1.1 / K) = 6.6 % (chi-square with ~2K/1.1 degrees of freedom) and a band of m bins by
    6.6 % / sqrt(m / 1.5) (neighbouring Hann bins overlap). The tolerance is 4 of those
    sigmas plus 2 % for the window's leakage bias. Measured over 8 seeds x 21 bands: worst
    band 3.6 sigma (without the 2 %); this seed's worst is 1.9 sigma.
    """
    dt, steps, segment = 0.1, 2 ** 15, 1024
    wind = WindField(GUSTY, dt, model_generators(0, range(4), 'wind'))
    gusts = wind.series(steps) - wind.mean
    f, psd = welch(gusts, fs=1.0 / dt, nperseg=segment, axis=0)
    psd = psd.mean(axis=1)
    p = wind.parameters
    segments = 4 * (2 * steps // segment - 1)
    per_bin = math.sqrt(1.1 / segments)
    edges = np.logspace(math.log10(0.03), math.log10(4.0), 8)
    for j, component in enumerate('uvw'):
        model = sampled_dryden_psd(f, p.sigmas[j], p.lengths[j], p.airspeed, component, 10.0)
        for low, high in zip(edges, edges[1:]):
            band = (f >= low) & (f < high)
            ratio = psd[band, j].mean() / model[band].mean()
            tolerance = 4.0 * per_bin / math.sqrt(max(1.0, band.sum() / 1.5)) + 0.02
            assert ratio == pytest.approx(1.0, abs=tolerance), (component, low, high)


def test_batched_and_scalar_winds_of_a_vehicle_are_identical():
    batch = WindField(GUSTY, 0.001, model_generators(5, [0, 1, 2], 'wind'))
    alone = WindField.single(GUSTY, 0.001, seed=5, vehicle_index=2)
    for _ in range(200):
        assert alone.step_one() == tuple(batch.step()[2])
    series = WindField(GUSTY, 0.001, model_generators(5, [0, 1, 2], 'wind')).series(200)
    assert np.array_equal(series[-1], batch.velocity)


def test_mean_wind_without_gusts_and_still_air_by_default():
    calm = WindField(WindConfig(), 0.001, model_generators(1, [0], 'wind'))
    assert calm.step().tolist() == [[0.0, 0.0, 0.0]]
    steady = WindField(WindConfig(enabled=True, speed_20ft=6.0, direction=math.pi / 2,
                                  gusts=False), 0.001, model_generators(1, [0], 'wind'))
    mean = dryden_parameters(steady.config).mean_speed
    np.testing.assert_allclose(steady.step(), [[0.0, mean, 0.0]], atol=1e-12)


def test_gusts_start_stationary_with_the_model_variance():
    wind = WindField(GUSTY, 0.001, model_generators(2, range(4000), 'wind'))
    spread = np.std(wind.gust, axis=0)
    np.testing.assert_allclose(spread, wind.parameters.sigmas, rtol=0.06)


def test_body_drag_is_quadratic_in_airspeed_at_the_centre_of_pressure():
    drag = DragParameters(body=(0.01, 0.02, 0.03), centre_of_pressure=(0.0, 0.0, -0.05))
    force, torque = drag_wrench_one(drag, 0.23, (3.0, -4.0, 0.0), (0, 0, 0), (0, 0, 0, 0))
    assert force == pytest.approx((-5.0 * 0.01 * 3.0, 5.0 * 0.02 * 4.0, 0.0))
    # r_cp x D with r_cp = (0, 0, -0.05): (0.05 D_y, -0.05 D_x, 0).
    assert torque == pytest.approx((0.05 * force[1], -0.05 * force[0], 0.0))


def test_rotor_drag_torques_on_the_stand_have_the_closed_form():
    arm, h, kd, kz = 0.23, 0.04, 1.2e-4, 2.3e-4
    drag = DragParameters(rotor=(kd, kz), rotor_height=h)
    speeds = np.array([[200.0, 210.0, 220.0, 230.0]])
    # Level vehicle on the stand, wind W along +x: air velocity (-W, 0, 0) in the body.
    w = 5.0
    torque = stand_torque(drag, arm, [[w, 0.0, 0.0]], [[0.0, 0.0, 0.0]], speeds)[0]
    total = speeds.sum()
    assert torque == pytest.approx([0.0, h * kd * w * total,
                                    kd * w * arm * (speeds[0, 1] - speeds[0, 3])])
    # A roll rate is damped by the axial rotor drag: tau_x = -k_z l^2 p (w2 + w4).
    p = 0.5
    _, damping = drag_wrench(DragParameters(rotor=(0.0, kz)), arm, [[0.0, 0.0, 0.0]],
                             [[p, 0.0, 0.0]], speeds)
    assert damping[0] == pytest.approx([-kz * arm ** 2 * p * (210.0 + 230.0), 0.0, 0.0])


def test_batched_drag_equals_drag_of_each_vehicle_alone():
    drag = DragParameters(body=(5e-3, 5e-3, 1e-2), rotor=(1.19e-4, 2.32e-4), rotor_height=0.03,
                          centre_of_pressure=(0.01, 0.0, -0.02))
    rng = np.random.default_rng(1)
    air, rates = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    speeds = rng.uniform(150.0, 300.0, size=(5, 4))
    force, torque = drag_wrench(drag, 0.23, air, rates, speeds)
    for k in range(5):
        alone = drag_wrench_one(drag, 0.23, air[k], rates[k], speeds[k])
        assert alone == (tuple(force[k]), tuple(torque[k]))


def test_zero_coefficients_give_no_wrench():
    drag = DragParameters()
    assert drag.neutral
    force, torque = drag_wrench(drag, 0.23, [[3.0, 1.0, -2.0]], [[1.0, 2.0, 3.0]],
                                [[200.0] * 4])
    assert not force.any() and not torque.any()


@pytest.mark.parametrize('build, message', [
    (lambda: WindConfig.from_mapping({'speed': 3}), r"realism\.wind: unknown key 'speed'"),
    (lambda: WindConfig(altitude=400.0), r'realism\.wind\.altitude = 400: must be'),
    (lambda: WindConfig(speed_20ft=-1.0), r'realism\.wind\.speed_20ft = -1'),
    (lambda: DragParameters(body=(0.1, 0.1)), r'realism\.drag\.body = .*list of 3'),
    (lambda: DragParameters(rotor=(-1.0, 0.0)), r'realism\.drag\.rotor\[0\] = -1'),
])
def test_configuration_errors_name_the_key(build, message):
    with pytest.raises(RealismConfigError, match=message):
        build()
