# The paper's tracking task flown by the direct Lyapunov controller (not in the paper).
name: paper_tracking_lyapunov
description: Roll 20 deg @ 0.5 rad/s, yaw 10 deg @ 0.1 rad/s, Lyapunov law
controller: lyapunov
duration: 63.0
trajectory: {preset: paper}
analysis: {kind: tracking, transient: 2.0}
