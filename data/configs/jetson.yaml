# The online mode on an NVIDIA Jetson (JetPack 6, Orin / Xavier NX): YOLO11n-pose as a
# TensorRT FP16 engine on the GPU, a D435i at 640x480 @ 30 Hz, the fixed-lag smoother.
# Export the engine on the device first (docs/jetson.md):
#   yolo export model=yolo11n-pose.pt format=engine half=True imgsz=640 device=0
# and run from the directory holding it (or give an absolute path under pose.weights):
#   cbgraph online --source realsense --config data/configs/jetson.yaml
estimator:
  kind: smoother
  on_bad_stamp: error
  gate:
    kind: chi2
    chi2_threshold: 9.0
  depth_noise:
    kind: d435i
    subpixel_px: 0.08
    fx_px: 427.0             # D435 depth fx at 848x480 / aligned 640x480
    baseline_m: 0.050
    floor_m: 0.02
  keypoint_noise:
    kind: proportional
    relative: 0.06
    floor_m: 0.05
  smoother:
    backend: incremental
    lag_s: 1.0
    robust: huber
    robust_threshold: 1.345
    accel_sigma_mps2: 1.0

frontend:
  pose:
    weights: yolo11n-pose.engine   # TensorRT engine exported on this device (not portable)
    device: "0"                    # the Jetson's GPU
    half: true                     # FP16, as exported
    imgsz: 640                     # must equal the export's imgsz (engines are fixed-size)
    conf: 0.25
  tracker:
    kind: bytetrack                # no ReID features needed; cheaper than BoT-SORT on the CPU side
    stages: single
  target:
    select: largest
    lost_frames: 15
  shline:
    min_confidence: 0.5
    on_partial: same_side
  depth:
    samples: null
    min_m: 0.26
    max_m: 10.0
    statistic: median
    sigma: samples
  monocular:
    kind: pinhole

online:
  stale_after_s: 0.3
  max_reading_age_s: 0.5
  telemetry_window: 4096
  realsense:
    width_px: 640
    height_px: 480
    fps: 30
    wait_timeout_ms: 1000
  ros2:
    color_topic: /camera/camera/color/image_raw
    depth_topic: /camera/camera/aligned_depth_to_color/image_raw
    camera_info_topic: /camera/camera/color/camera_info
    sync_slop_s: 0.02
    diagnostics_period_s: 1.0
