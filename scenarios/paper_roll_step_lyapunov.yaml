# The seed paper's Fig. 2: roll step with the direct Lyapunov controller, k1 = k2 = 0.05,
# k3 = 0.5. The paper does not give the step size; 20 degrees (its tracking amplitude).
name: paper_roll_step_lyapunov
description: Roll step 0 -> 20 deg, Lyapunov law (paper Fig. 2)
controller: lyapunov
gains: [0.05, 0.05, 0.5]
duration: 30.0
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {kind: step}
paper: {step.roll.overshoot_pct: 17.0, step.roll.settling_time: 23.0}
