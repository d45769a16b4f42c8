# The paper's step task flown by the fuzzy-Lyapunov controller (not in the paper).
name: paper_roll_step_fuzzy
description: Roll step 0 -> 20 deg, fuzzy-Lyapunov law
controller: fuzzy
duration: 30.0
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {kind: step}
