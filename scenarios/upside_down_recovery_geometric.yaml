# Recovery from upside down (roll 180 deg) to level with the geometric SO(3) law: the
# antipodal extension of docs/CONTROLLERS.md takes it off Lee's 180 deg equilibrium.
name: upside_down_recovery_geometric
description: Recovery from upside down to level, geometric law
controller: geometric
duration: 5.0
initial_attitude_deg: [180.0, 0.0, 0.0]
setpoint_deg: [0.0, 0.0, 0.0]
analysis: {kind: step}
