# The paper's step task flown by the fuzzy-Lyapunov law with OUR rule base that moves from rest
# (quad_control/config/fuzzy_lyapunov_from_rest.yaml; not the paper's). With the paper's rule
# base (paper_roll_step_fuzzy.yaml) the vehicle stays at 0: no rule fires at e_dot = 0.
name: paper_roll_step_fuzzy_from_rest
description: Roll step 0 -> 20 deg, fuzzy-Lyapunov law, our from-rest rule base
controller: fuzzy
fuzzy_file: fuzzy_lyapunov_from_rest  # quad_control/config/fuzzy_lyapunov_from_rest.yaml
duration: 30.0
setpoint_deg: [20.0, 0.0, 0.0]
analysis: {kind: step}
