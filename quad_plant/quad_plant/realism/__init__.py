"""
Realism models for robustness studies (issue #14): pure cores, no ROS, all off by default.

* :mod:`~quad_plant.realism.imu`: IMU white noise, bias random walk, turn-on bias, rate, delay
* :mod:`~quad_plant.realism.orientation`: Mahony filter (estimated attitude on the test stand)
* :mod:`~quad_plant.realism.battery`: LiPo pack, sag under load, voltage cap, BatteryState
* :mod:`~quad_plant.realism.faults`: motor efficiency loss, dead, stuck, damaged propeller
* :mod:`~quad_plant.realism.wind`: Dryden turbulence and the body/rotor drag model
* :mod:`~quad_plant.realism.delay`: transport delay in whole physics steps
* :mod:`~quad_plant.realism.streams`: one random generator per (seed, vehicle, model)
* :mod:`~quad_plant.realism.config`: the scenario file's ``realism:`` section

docs/REALISM.md lists every parameter, its default and source, and how the plant calls them.
"""

from quad_plant.realism.checks import RealismConfigError
from quad_plant.realism.config import realism_from_mapping, RealismConfig

__all__ = ['RealismConfig', 'RealismConfigError', 'realism_from_mapping']
