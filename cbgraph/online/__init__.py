"""The ROS 2 side of the online mode: message conversion (`ros_convert`, pure functions) and
the rclpy node (`ros2_node`, rclpy imported only there) over the one frame loop
(`cbgraph.pipeline.loop.FrameLoop`)."""

__all__: list[str] = []
