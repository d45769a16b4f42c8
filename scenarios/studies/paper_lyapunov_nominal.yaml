# Tune the Lyapunov law's k1 (roll) and k3 (yaw) on the paper's two tasks, nominal OS4.
# Run: tune scenarios/studies/paper_lyapunov_nominal.yaml --out out/tune/nominal
# (README "Optimising the constants"). k2 (pitch) stays at the paper's 0.05: neither task
# moves pitch, so the cost does not see it.
name: paper_lyapunov_nominal
description: >-
  The paper's roll step and roll/yaw tracking, Lyapunov law, nominal OS4: settling time and
  overshoot of the step plus the tracking RMS errors.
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
optimizer: {popsize: 8, maxiter: 15}
seed: 1
