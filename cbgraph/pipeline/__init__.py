"""The frame loop and what runs it (import the modules directly):

- `loop`: `FrameLoop` (feed -> front end -> estimators -> sinks, one fault policy,
  per-stage telemetry), the `FrontEnd` protocol, `validate_frame`.
- `frontends`: `CameraFrontEnd` (real images through the network), `SimFrameFrontEnd`.
- `records`: `LoopOutput` (estimate, age, stale flag and reason), `grow_stale`.
- `telemetry`: `LatencyTelemetry` (ring buffers; p50 / p99 / max per stage).
- `config`: the `online:` section (`OnlineConfig`, `Ros2Config`).
- `offline`: `run_offline`, a recording through the loop into the run directory.

The feeds (lockstep, newest-frame) and the sources they read are in `cbgraph.sources`.
"""

__all__: list[str] = []
