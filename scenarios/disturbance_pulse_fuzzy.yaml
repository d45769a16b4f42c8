name: disturbance_pulse_fuzzy
description: Level hold with a 0.05 N m x 0.2 s roll torque pulse at 5 s, fuzzy-Lyapunov law
controller: fuzzy
duration: 20.0
setpoint_deg: [0.0, 0.0, 0.0]
disturbance: {start: 5.0, duration: 0.2, torque: [0.05, 0.0, 0.0]}
analysis: {kind: step}
