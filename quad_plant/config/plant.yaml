# Parameters of quad_plant/plant_node (ros2 run ... --ros-args --params-file this).
/**:
  ros__parameters:
    vehicle_file: ""          # empty = share/quad_msgs_util/config/os4.yaml
    mode: attitude            # attitude (test stand) | free_flight
    time_mode: realtime       # realtime | lockstep
    physics_step: 0.001       # s
    publish_rate: 500.0       # Hz (= control rate)
    initial_attitude: [0.0, 0.0, 0.0]   # rad
    command_timeout: 0.1      # s, realtime failsafe
    failsafe: hover           # hover | off
    lockstep_timeout: 0.5     # s wall, re-publish an unanswered state; longer without = stalled
    multiple_command_sources: warn  # warn | refuse: more than one motor_command publisher
