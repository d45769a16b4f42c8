"""The scenario file's ``realism:`` section and the random streams (realism.config, .streams)."""

import numpy as np
import pytest
from quad_plant.realism import realism_from_mapping, RealismConfig, RealismConfigError
from quad_plant.realism.config import SECTIONS
from quad_plant.realism.streams import model_generator, model_generators
import yaml

EXAMPLE = """
realism:
  seed: 7
  imu: {gyroscope_noise_density: 1.7e-4, gyroscope_random_walk: 1.9e-5,
        accelerometer_noise_density: 2.0e-3, accelerometer_random_walk: 3.0e-3,
        update_rate: 500.0, delay: 0.002}
  orientation: {estimator: mahony, kp: 2.0, ki: 1.0}
  battery: {enabled: true, capacity: 2.2, internal_resistance: 0.045}
  faults:
    - {kind: propeller, motor: 2, start: 5.0, end: 10.0, thrust_scale: 0.8, drag_scale: 1.0}
    - {kind: dead, motor: 4, start: 12.0, end: .inf}
  wind: {enabled: true, speed_20ft: 5.0, direction: 0.0, altitude: 2.0}
"""


def test_absent_or_empty_section_changes_nothing():
    for data in (None, {}):
        config = realism_from_mapping(data)
        assert config == RealismConfig() and not config.active
    assert not RealismConfig().imu.noisy and not RealismConfig().battery.enabled


def test_a_full_section_parses():
    config = realism_from_mapping(yaml.safe_load(EXAMPLE)['realism'])
    assert config.active and config.seed == 7
    assert config.imu.delay == 0.002 and config.imu.update_rate == 500.0
    assert config.orientation.estimator == 'mahony'
    assert config.battery.enabled and config.battery.cells == 3
    assert [f.kind for f in config.faults] == ['propeller', 'dead']
    assert config.faults[1].end == float('inf')
    assert config.wind.speed_20ft == 5.0 and config.wind.gusts


@pytest.mark.parametrize('data, message', [
    ([1, 2], r'realism must be a mapping of settings, not list'),
    ({'noise': {}}, r"realism: unknown key 'noise': allowed keys are " + ', '.join(SECTIONS)),
    ({'seed': 1.5}, r'realism\.seed = 1\.5: must be an integer >= 0'),
    ({'seed': True}, r'realism\.seed = True: must be an integer'),
    ({'imu': [1]}, r'realism\.imu must be a mapping'),
    ({'imu': {'update_rate': 0}}, r'realism\.imu\.update_rate = 0: must be a finite number > 0'),
    ({'imu': {'accelerometer_noise_density': float('nan')}},
     r'realism\.imu\.accelerometer_noise_density = nan'),
    ({'orientation': {'estimator': 'madgwick'}}, r'estimator = .madgwick.: must be one of'),
    ({'battery': {'internal_resistance': -0.1}}, r'realism\.battery\.internal_resistance'),
    ({'faults': [{'kind': 'dead', 'motor': 2, 'start': -1}]},
     r'realism\.faults\[0\]\.start = -1: must be a finite number >= 0'),
    ({'wind': {'gusts': 1}}, r'realism\.wind\.gusts = 1: must be true or false'),
])
def test_bad_settings_give_one_line_errors_naming_the_key(data, message):
    with pytest.raises(RealismConfigError, match=message) as error:
        realism_from_mapping(data)
    assert '\n' not in str(error.value)


def test_each_vehicle_and_model_has_its_own_reproducible_stream():
    draw = [model_generator(3, 1, 'imu').standard_normal(4) for _ in range(2)]
    assert np.array_equal(draw[0], draw[1])
    others = [model_generator(3, 2, 'imu'), model_generator(3, 1, 'wind'),
              model_generator(4, 1, 'imu')]
    for generator in others:
        assert not np.array_equal(generator.standard_normal(4), draw[0])
    batch = model_generators(3, [0, 1, 2], 'imu')
    assert np.array_equal(batch[1].standard_normal(4), draw[0])
    with pytest.raises(ValueError, match="model = 'gps'"):
        model_generator(3, 0, 'gps')
    with pytest.raises(RealismConfigError, match=r'realism\.seed = -2'):
        model_generator(-2, 0, 'imu')
