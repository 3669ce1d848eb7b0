"""Recorded runs in: ROS 1 / ROS 2 bags through rosbags, image decoding, colour-depth
pairing, camera_info, and motion-capture ground truth.

Modules (import them directly; this package imports nothing so that `cbgraph.config` can
load `sources.config` cheaply):

- `config`: the `source:` configuration section (`SourceConfig`, `GroundTruthConfig`).
- `bag`: `BagSource` (paired `Frame`s with intrinsics, `SourceStats`; `lazy=True`:
  `LazyFrame`s decoded on first access).
- `ego`: `EgoVelocity`, the drone's own velocity from a TwistStamped topic.
- `registration`: depth-to-colour registration data of librealsense (Viewer) recordings.
- `images`: `decode_color`, `decode_depth_m` (raw, jpeg/png, compressedDepth).
- `camera_info`: `intrinsics_from_camera_info`.
- `ground_truth`: `GroundTruth` from two PoseStamped topics or a `t_ns,distance_m` CSV.
"""

__all__: list[str] = []
