"""
The ROS runtime shared by every node and tool: rclpy start/stop, executor, codecs, QoS, parameters.

Owns: node start-up and shutdown (node_runtime), the lean executor and every private rclpy use
(lean_executor, rclpy_compat), the control loop's CDR codec (cdr_codec) and the raw-subscription
reader (serialized_input), message conversions, QoS profiles built from the interface table
(qos_profiles), parameter declaration with descriptors, and the latency histogram of the nodes'
diagnostics. May import: rclpy and the message packages, numpy, and the pure top level of
quad_msgs_util (interface, parameter_table, cdr_bytes, attitude_math). Not bag, analysis or cli.
"""
