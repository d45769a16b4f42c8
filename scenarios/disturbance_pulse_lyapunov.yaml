# Hold level attitude; a 0.05 N m roll torque pulse for 0.2 s at t = 5 s (about a third of
# the largest roll torque the rotors can make around hover).
name: disturbance_pulse_lyapunov
description: Level hold with a 0.05 N m x 0.2 s roll torque pulse at 5 s, Lyapunov law
controller: lyapunov
duration: 20.0
setpoint_deg: [0.0, 0.0, 0.0]
disturbance: {start: 5.0, duration: 0.2, torque: [0.05, 0.0, 0.0]}
analysis: {kind: step}
