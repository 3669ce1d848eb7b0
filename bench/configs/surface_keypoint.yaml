# default.yaml (2026-12-24) with the keypoint, not the newest kept depth reading, choosing
# between two surfaces the depth history vouches for alike (keypoint_check.surface_judge:
# keypoint; docs/depth-bias.md, "Two surfaces told apart by the keypoint").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/surface_keypoint.yaml --seeds 20
extends: default
estimator:
  keypoint_check:
    surface_judge: keypoint
