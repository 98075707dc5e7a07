"""The rosbag2/MCAP bag format: writer, reader, recovery, integrity, metadata (docs/bags.md).
No ROS here; the recorder and player nodes are in hfd_control.nodes."""
