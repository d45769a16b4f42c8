# Parameters of quad_control/controller_node (ros2 run ... --ros-args --params-file this).
# Defaults are the seed paper's; see README "Parameters" for ranges. The gains of the pid,
# lqr and geometric laws (pid.*, lqr.*, geometric.*) are parameters too, declared from the
# laws' tables (names, defaults, ranges: docs/CONTROLLERS.md); not repeated here.
/**:
  ros__parameters:
    controller: lyapunov      # lyapunov | fuzzy | pid | lqr | geometric, switchable at run time
    k1: 0.05                  # Lyapunov roll damping gain (paper)
    k2: 0.05                  # Lyapunov pitch damping gain (paper)
    k3: 0.5                   # Lyapunov yaw damping gain (paper)
    fuzzy_file: ""            # empty = share/quad_control/config/fuzzy_lyapunov.yaml (the paper's);
                              # fuzzy_lyapunov_from_rest.yaml beside it (ours) moves from rest
    vehicle_file: ""          # empty = share/quad_msgs_util/config/os4.yaml
    blend_time: 0.2           # s, cross-fade when the law is switched
    tilt_compensation: true
    max_tilt: 1.3             # rad, setpoints beyond are clamped, trajectories rejected
    state_timeout: 0.2        # s without IMU = stale
    max_stamp_jump: 5.0       # s, an IMU stamped further ahead of the controller clock is rejected
    max_trajectory_points: 5000  # a longer trajectory is rejected from its point count
