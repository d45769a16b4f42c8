# Tune k1 and k3 on the paper's two tasks for the worst of 6 draws of inertia x [0.7, 1.3].
# Run: tune scenarios/studies/paper_lyapunov_inertia30.yaml --out out/tune/inertia30
# (README "Optimising the constants"). k2 (pitch) stays at the paper's 0.05: neither task
# moves pitch, so the cost does not see it.
name: paper_lyapunov_inertia30
description: >-
  The paper's roll step and roll/yaw tracking, Lyapunov law, OS4 with its inertia drawn
  within +-30 % (worst of 6 draws): settling time and overshoot of the step plus the
  tracking RMS errors.
scenarios: [../paper_roll_step_lyapunov.yaml, ../paper_tracking_lyapunov.yaml]
law: lyapunov
parameters:
  k1: [0.005, 1.0]
  k3: [0.05, 5.0]
cost:
  step.roll.settling_time: 1.0      # s
  step.roll.overshoot_pct: 0.1      # 10 % overshoot costs as much as 1 s of settling
  tracking.roll.rms_error: 100.0    # rad: 0.01 rad (0.57 deg) RMS costs 1
  tracking.yaw.rms_error: 100.0
missing_penalty: 100.0              # a step that never settles within the run
success:                            # for monte_carlo: a draw succeeds when all hold
  step.roll.settling_time: {max: 6.0}     # s
  step.roll.overshoot_pct: {max: 5.0}     # %
  tracking.roll.rms_error: {max: 0.19}    # rad (the law lags the 0.5 rad/s roll wave)
  tracking.yaw.rms_error: {max: 0.07}     # rad
optimizer: {popsize: 8, maxiter: 12}
seed: 1
robustness:
  draws: 6
  aggregate: worst
  inertia: {range: [0.7, 1.3]}      # one factor on Ixx, Iyy, Izz of the plant
