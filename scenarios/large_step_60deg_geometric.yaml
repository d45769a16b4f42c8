# Large-angle step: roll 0 -> 60 deg with the geometric law (docs/CONTROLLERS.md), default gains.
# Runs in-process today (run_scenario --in-process); over DDS once controller_node knows
# the law.
name: large_step_60deg_geometric
description: Roll step 0 -> 60 deg, geometric law
controller: geometric
duration: 10.0
setpoint_deg: [60.0, 0.0, 0.0]
analysis: {kind: step}
