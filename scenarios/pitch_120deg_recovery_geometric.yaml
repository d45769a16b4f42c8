# Recovery from 120 deg pitch (beyond the Euler singularity the plant's quaternion model
# integrates through) to level with the geometric SO(3) law; Psi never increases.
name: pitch_120deg_recovery_geometric
description: Recovery from 120 deg pitch to level, geometric law
controller: geometric
duration: 5.0
initial_attitude_deg: [0.0, 120.0, 0.0]
setpoint_deg: [0.0, 0.0, 0.0]
analysis: {kind: step}
