# Large-angle step: roll 0 -> 60 deg, where sin/cos nonlinearity and the exact ZYX
# kinematics matter (the paper's claim: stable "even at high angles").
name: large_step_60deg_lyapunov
description: Roll step 0 -> 60 deg, Lyapunov law
controller: lyapunov
duration: 30.0
setpoint_deg: [60.0, 0.0, 0.0]
analysis: {kind: step}
