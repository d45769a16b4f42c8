# A vehicle held level on the test stand with the IMU noise model on (issue #14): the analysis
# draws the Allan deviation of the recorded imu (allan_gyroscope.png, allan_accelerometer.png)
# with the configured densities as reference lines. RotorS' default IMU (twice the ADIS16448
# data sheet); 120 s so that the +1/2 slope of the bias random walk shows (it crosses the
# white noise near tau = sqrt(3) N / K = 15 s). The gyro sees the noise plus the small motion
# the law makes answering it; the accelerometer, gravity turned by that motion.
name: realism_imu_at_rest
description: Held level, PID, RotorS IMU noise (Allan deviation of the recorded imu)
controller: pid
duration: 120.0
setpoint_deg: [0.0, 0.0, 0.0]
analysis: {kind: step}
realism:
  seed: 2
  imu:
    gyroscope_noise_density: 3.39e-4
    gyroscope_random_walk: 3.88e-5
    accelerometer_noise_density: 4.0e-3
    accelerometer_random_walk: 6.0e-3
