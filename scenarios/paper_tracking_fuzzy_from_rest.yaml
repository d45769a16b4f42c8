# The seed paper's Fig. 3 tracking task (roll 20 deg at 0.5 rad/s, yaw 10 deg at 0.1 rad/s)
# flown by the fuzzy-Lyapunov law with OUR rule base that moves from rest
# (quad_control/config/fuzzy_lyapunov_from_rest.yaml; not the paper's). Compare with
# paper_tracking_fuzzy.yaml (the paper's rule base).
name: paper_tracking_fuzzy_from_rest
description: Roll 20 deg @ 0.5 rad/s, yaw 10 deg @ 0.1 rad/s, fuzzy-Lyapunov, our from-rest rules
controller: fuzzy
fuzzy_file: fuzzy_lyapunov_from_rest  # quad_control/config/fuzzy_lyapunov_from_rest.yaml
duration: 63.0
trajectory: {preset: paper}
analysis: {kind: tracking, transient: 2.0}
