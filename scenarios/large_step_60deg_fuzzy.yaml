name: large_step_60deg_fuzzy
description: Roll step 0 -> 60 deg, fuzzy-Lyapunov law
controller: fuzzy
duration: 30.0
setpoint_deg: [60.0, 0.0, 0.0]
analysis: {kind: step}
