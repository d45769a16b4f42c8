# The paper's roll step (Fig. 2: 0 -> 20 deg) with the realism models of issue #14 on, flown
# by the PID law: an ADIS16448-class IMU (Kalibr's example imu.yaml) with a 2 ms transport
# delay, a 3S LiPo pack, motor 2 losing 20 % of its torque at t = 3 s, and a 5 m/s (W20)
# Dryden wind with RotorPy's Hummingbird drag coefficients (an order of magnitude only: the
# OS4's are unknown). The paper's Lyapunov law (k1 = 0.05) loses the vehicle to this fault:
# its roll runs past 90 deg within a second and the tilt compensation saturates every motor
# (README, "Realism models"). Everything is seeded: a rerun gives the same bag.
name: realism_roll_step_pid
description: Roll step 0 -> 20 deg, PID, IMU noise + delay, battery, 20 % motor loss at 3 s, wind
controller: pid
duration: 30.0
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {kind: step, transient: 15.0}
realism:
  seed: 1
  imu:
    gyroscope_noise_density: 1.6968e-4       # rad/s/sqrt(Hz)
    gyroscope_random_walk: 1.9393e-5         # rad/s^2/sqrt(Hz)
    accelerometer_noise_density: 2.0e-3      # m/s^2/sqrt(Hz)
    accelerometer_random_walk: 3.0e-3        # m/s^3/sqrt(Hz)
    delay: 0.002                             # s, two physics steps
  battery: {enabled: true}
  faults:
    - {kind: efficiency, motor: 2, start: 3.0, scale: 0.8}
  wind: {enabled: true, speed_20ft: 5.0, direction: 0.0, altitude: 2.0}
  drag: {body: [5.0e-3, 5.0e-3, 1.0e-2], rotor: [1.19e-4, 2.32e-4], rotor_height: 0.02}
