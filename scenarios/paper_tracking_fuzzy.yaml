# The seed paper's Fig. 3: roll 20 deg at 0.5 rad/s and yaw 10 deg at 0.1 rad/s tracked by
# the fuzzy-Lyapunov controller (Table 1 with the corrected 'zero' sets, rules R1-R18).
# Duration: one yaw period (2 pi / 0.1 = 62.8 s). Pitch is held at 0 (the paper shows only
# roll and yaw).
name: paper_tracking_fuzzy
description: Roll 20 deg @ 0.5 rad/s, yaw 10 deg @ 0.1 rad/s, fuzzy-Lyapunov (paper Fig. 3)
controller: fuzzy
duration: 63.0
trajectory: {preset: paper}
analysis: {kind: tracking, transient: 2.0}
