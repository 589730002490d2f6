"""rosbag2 (Jazzy, MCAP storage) bags without ROS: writer, reader, repair, message definitions
(docs/bags.md). Each module is imported on its own: ``msgdefs`` alone does not load the mcap library.
"""
