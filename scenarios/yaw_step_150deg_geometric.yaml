# Large yaw step 0 -> 150 deg with the geometric SO(3) law (Lee et al. 2010), default gains.
name: yaw_step_150deg_geometric
description: Yaw step 0 -> 150 deg, geometric law
controller: geometric
duration: 10.0
setpoint_deg: [0.0, 0.0, 150.0]
analysis: {kind: step}
