# Parameters of quad_control/controller_node (ros2 run ... --ros-args --params-file this).
# Defaults are the seed paper's; see README "Parameters" for ranges.
/**:
  ros__parameters:
    controller: lyapunov      # lyapunov | fuzzy, switchable at run time
    k1: 0.05                  # Lyapunov roll damping gain (paper)
    k2: 0.05                  # Lyapunov pitch damping gain (paper)
    k3: 0.5                   # Lyapunov yaw damping gain (paper)
    fuzzy_file: ""            # empty = share/quad_control/config/fuzzy_lyapunov.yaml
    vehicle_file: ""          # empty = share/quad_plant/config/os4.yaml
    blend_time: 0.2           # s, cross-fade when the law is switched
    tilt_compensation: true
    max_tilt: 1.3             # rad, setpoints beyond are clamped
    state_timeout: 0.2        # s without IMU = stale
