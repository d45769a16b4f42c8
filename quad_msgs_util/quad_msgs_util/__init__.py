"""
What the plant, the controller and the tools share, below both plant and controller.

The top level is pure (no rclpy): the vehicle model both sides know (vehicle_parameters,
propeller_model, motor_model), attitude_math, the bounded yaml_reader, the interface table
(topics, types, QoS, axis and rotor names), parameter_table, and cdr_bytes. Subpackages by job:
``ros`` (rclpy runtime), ``bag`` (rosbag2 writer and recorder), ``analysis`` (metrics, figures,
reports; pure) and ``cli`` (the record/analyze verbs and CLI glue). See docs/ARCHITECTURE.md.
"""
