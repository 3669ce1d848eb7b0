# The online mode on an NVIDIA Jetson (JetPack 6, Orin / Xavier NX): YOLO11n-pose as a
# TensorRT FP16 engine on the GPU, a D435i at 640x480 @ 30 Hz, the fixed-lag smoother.
# Built on default.yaml: its guards (chi-square gate with lock-out recovery, the keypoint
# cross-check) and everything else stay on; only what differs on the Jetson is set here.
# Export the engine on the device first (docs/jetson.md; scripts/jetson_bench.sh does it
# and runs the online benchmark):
#   cbgraph export --format engine --half --imgsz 640 --device 0 --output .
# and run from the directory holding it (or give an absolute path under pose.weights):
#   cbgraph online --source realsense --config jetson
extends: default
estimator:
  depth_noise:
    fx_px: 427.0             # D435 depth fx at 848x480 / aligned 640x480

frontend:
  pose:
    weights: yolo11n-pose.engine   # TensorRT engine exported on this device (not portable)
    device: "0"                    # the Jetson's GPU
    half: true                     # FP16, as exported
    imgsz: 640                     # must equal the export's imgsz (engines are fixed-size)
  tracker:
    kind: bytetrack                # no ReID features needed; cheaper than BoT-SORT on the CPU side

online:
  realsense:
    width_px: 640
    height_px: 480
    fps: 30
