"""cocpg_ros: ROS 2 nodes and command-line tools around cocpg_core."""
