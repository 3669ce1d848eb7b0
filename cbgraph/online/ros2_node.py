"""The ROS 2 node: a thin rclpy adapter over `FrameLoop` (rclpy imported only here).

Subscribes to colour, aligned depth and camera_info (sensor-data QoS) through
message_filters' ApproximateTimeSynchronizer; each synchronised triple becomes a `Frame`
pushed into a one-slot `PushFeed`; the runner, on its own thread, publishes every output
as `sensor_msgs/Range` and `std_msgs/Float64MultiArray`; a timer publishes
`diagnostic_msgs/DiagnosticArray`. The operator confirms (true) or rejects (false) a
captured target with a `std_msgs/Bool` on `online.ros2.confirm_topic`
(`ros2 topic pub --once /cbgraph_distance/confirm_target std_msgs/msg/Bool "{data: true}"`);
until then the estimate's `identity` field is 1 (unconfirmed). Parameters: `config` (a
cbgraph YAML, the same file the CLI takes; its `online.ros2` section names the topics) and
`estimator` (overrides `estimator.kind`).

Run it (a sourced ROS 2 Humble or later, cbgraph installed in the same Python):
    python -m cbgraph.online.ros2_node --ros-args -p config:=data/configs/jetson.yaml
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence
from typing import Any

from cbgraph.sources.errors import DependencyMissingError

__all__ = ["import_rclpy", "main"]

ROS_HINT = (
    "the ROS 2 node needs rclpy and message_filters, which come with ROS 2 (not from PyPI): "
    "install ROS 2 Humble or later, `source /opt/ros/humble/setup.bash`, and run cbgraph "
    "from that Python"
)


def import_rclpy() -> Any:
    try:
        import rclpy
    except ImportError as exc:
        raise DependencyMissingError(f"{ROS_HINT} (import failed: {exc})") from exc
    return rclpy


def build_node(rclpy: Any) -> Any:
    """The node class, defined once rclpy is importable."""
    import message_filters
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, Image, Range
    from std_msgs.msg import Bool, Float64MultiArray

    from cbgraph.clock import MonotonicClock
    from cbgraph.config import load_config, with_estimator
    from cbgraph.errors import InputError
    from cbgraph.online.ros_convert import (
        RclpyMessages,
        apply_confirmation,
        diagnostics_message,
        estimate_message,
        frame_from_messages,
        range_message,
    )
    from cbgraph.pipeline.frontends import build_front_end
    from cbgraph.pipeline.loop import FrameLoop
    from cbgraph.pipeline.records import LoopOutput
    from cbgraph.sources.camera_info import stamp_ns
    from cbgraph.sources.feed import Arrival, PushFeed
    from estimators.registry import create

    class DistanceNode(Node):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__("cbgraph_distance")
            config_path = self.declare_parameter("config", "").value or None
            kind = self.declare_parameter("estimator", "").value or None
            self.config = with_estimator(load_config(config_path), kind)
            ros = self.config.online.ros2
            self.ros = ros
            self.messages = RclpyMessages()
            self.clock = MonotonicClock()
            self.feed = PushFeed()
            self.last_output: LoopOutput | None = None
            self.frame_id = ros.frame_id
            self.runner = FrameLoop(
                self.feed,
                build_front_end(self.config),
                create(self.config.estimator),
                config=self.config.online,
                clock=self.clock,
                sinks=[self._publish],
            )
            subs = [
                message_filters.Subscriber(
                    self, Image, ros.color_topic, qos_profile=qos_profile_sensor_data
                ),
                message_filters.Subscriber(
                    self, Image, ros.depth_topic, qos_profile=qos_profile_sensor_data
                ),
                message_filters.Subscriber(
                    self, CameraInfo, ros.camera_info_topic, qos_profile=qos_profile_sensor_data
                ),
            ]
            self.sync = message_filters.ApproximateTimeSynchronizer(
                subs, ros.sync_queue_size, ros.sync_slop_s
            )
            self.sync.registerCallback(self._on_frames)
            self.range_pub = self.create_publisher(Range, ros.range_topic, 10)
            self.estimate_pub = self.create_publisher(Float64MultiArray, ros.estimate_topic, 10)
            self.diag_pub = self.create_publisher(DiagnosticArray, ros.diagnostics_topic, 10)
            self.confirm_sub = self.create_subscription(
                Bool, ros.confirm_topic, self._on_confirm, 10
            )
            self.timer = self.create_timer(ros.diagnostics_period_s, self._diagnostics)
            self._stop = threading.Event()
            self.worker = threading.Thread(target=self._loop, name="cbgraph-online", daemon=True)
            self.worker.start()

        def _on_frames(self, color: Any, depth: Any, info: Any) -> None:
            try:
                frame = frame_from_messages(
                    color, depth, info, depth_scale_m=self.config.source.depth_scale_m
                )
            except InputError as exc:
                self.runner.telemetry.count("corrupt_frame")
                self.runner.last_errors["corrupt_frame"] = str(exc)
                return
            if not self.frame_id:
                self.frame_id = color.header.frame_id
            # Transport delay on the ROS clock, carried over to the loop's monotonic clock.
            delay_ns = max(0, self.get_clock().now().nanoseconds - stamp_ns(color.header))
            self.feed.push(
                Arrival(frame=frame, t_ns=frame.t_ns, capture_ns=self.clock.now_ns() - delay_ns)
            )

        def _on_confirm(self, message: Any) -> None:
            if apply_confirmation(self.runner.front_end, message):
                answer = "confirmed" if message.data else "rejected"
                self.get_logger().info(f"operator {answer} the target")

        def _loop(self) -> None:
            self.runner.run(should_stop=self._stop.is_set)

        def _publish(self, output: LoopOutput) -> None:
            self.last_output = output
            self.range_pub.publish(range_message(self.messages, output, self.ros, self.frame_id))
            self.estimate_pub.publish(estimate_message(self.messages, output))

        def _diagnostics(self) -> None:
            msg = diagnostics_message(
                self.messages,
                self.runner.summary(),
                self.get_clock().now().nanoseconds,
                hardware_id=self.frame_id,
                last_output=self.last_output,
            )
            self.diag_pub.publish(msg)

        def shutdown(self) -> None:
            self._stop.set()
            self.feed.close()
            self.worker.join(timeout=2.0)
            self.get_logger().info("\n" + self.runner.report())

    return DistanceNode


def main(argv: Sequence[str] | None = None) -> int:
    rclpy = import_rclpy()
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    node = build_node(rclpy)()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
