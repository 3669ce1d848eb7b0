"""The online fixed-lag mode: the real-time loop, its telemetry, live sources and the ROS 2 node.

Modules (import them directly; nothing heavy is imported here, so `cbgraph.config` can load
`online.config` cheaply; pyrealsense2 and rclpy are imported only when used):

- `config`: the `online:` section (`OnlineConfig`, `RealSenseConfig`, `Ros2Config`).
- `clock`: `MonotonicClock`, `ManualClock`.
- `feed`: `Arrival`, one-slot `Mailbox`, `ThreadedFeed` (producer thread), `ScheduledFeed`.
- `runner`: `OnlineRunner`, the `FrontEnd` protocol, `validate_frame`.
- `records`: `OnlineOutput` (estimate, age, stale flag and reason), `grow_stale`.
- `telemetry`: `LatencyTelemetry` (ring buffers; p50 / p99 / max per stage).
- `sources`: `paced` replay, `BagReplaySource`, `SimMeasurementSource`.
- `realsense`: `RealSenseSource` (pyrealsense2).
- `ros_convert`: ROS messages <-> frames / outputs / diagnostics (pure functions).
- `ros2_node`: the rclpy node over the same runner.
"""

__all__: list[str] = []
