"""
A realism scenario flown in-process and analysed as run_scenario does (issue #14).

The bag's imu carries the noise model's covariances, and the bag has the battery topic and the
fault events in /diagnostics as the plant node would publish them; the analysis reports the
attitude jitter at steady state and the battery, and, since the IMU noise is on, draws the
Allan deviation of the recorded imu (the vehicle held level) and reads the white-noise density
back near the configured one.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.integration

DENSITY = 3.39e-4  # RotorS' default gyro noise density [rad/s/sqrt(Hz)]


def test_in_process_realism_bag_has_jitter_and_allan(tmp_path) -> None:
    from quad_control.cli.run_scenario import analyse, run_in_process
    from quad_control.simulation.scenario import scenario_from_mapping
    from quad_msgs_util.analysis import read_bag_series
    scenario = scenario_from_mapping({
        'name': 'held_level', 'controller': 'pid', 'duration': 1.5,
        'setpoint_deg': [0.0, 0.0, 0.0], 'analysis': {'kind': 'step', 'transient': 0.3},
        'realism': {'seed': 6, 'imu': {'gyroscope_noise_density': DENSITY,
                                       'accelerometer_noise_density': 4.0e-3},
                    'battery': {'enabled': True},
                    'faults': [{'kind': 'efficiency', 'motor': 1, 'start': 0.02, 'end': 0.06,
                                'scale': 0.95}]}},
        str(tmp_path / 'held_level.yaml'))
    bag = tmp_path / 'bag'
    run_in_process(scenario, str(bag))
    series = read_bag_series(bag)
    assert len(series.get('imu')) == 750
    battery = series.get('battery')  # as the plant node publishes it: 10 Hz of simulated time
    assert len(battery) == 15 and battery.t[0] == pytest.approx(0.002)
    results = analyse(scenario, str(bag), str(tmp_path))
    metrics = results['runs']['held_level']
    assert 0.0 < metrics['jitter']['roll']['attitude_rms'] < 1e-3  # noise-driven, small
    density = metrics['allan']['gyroscope']['noise_density']
    assert density == pytest.approx(DENSITY, rel=0.15), density
    assert {'allan_gyroscope', 'allan_accelerometer'} <= set(results['figures'])
    assert 11.0 < metrics['battery']['min_voltage'] < 12.6
    assert metrics['fault_events'] == [  # from the bag's /diagnostics, as a DDS run's
        'fault 0 start at t=0.020 s: motor 1 efficiency torque x0.95',
        'fault 0 end at t=0.060 s: motor 1 efficiency torque x0.95']
    report = (tmp_path / 'report.md').read_text(encoding='utf-8')
    assert 'jitter.roll.attitude_rms [rad]' in report
