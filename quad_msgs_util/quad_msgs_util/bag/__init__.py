"""
rosbag2 bags as ROS 2 Jazzy writes them: writer, MCAP and sqlite3 storage, recovery, recorder.

Owns: bag_writer (crash-tolerant, pure Python), mcap_storage and sqlite3_storage, rosbag2_format
(metadata.yaml, type descriptions), rosbags_compat (the one place using rosbags beyond its
readers),
receive_time, recording_qos and topic_selection (pure rules of the recorder), and recorder_node
(the
only module here that imports rclpy). May import: the pure top level of quad_msgs_util, mcap,
rosbags, and, in recorder_node only, quad_msgs_util.ros. Not analysis or cli.
"""
