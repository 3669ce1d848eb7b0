# default.yaml (2026-12-23) with the person's scale taught by depth out to 6 m instead of
# 4 m: between 4 and 6 m the overshoot's prior sigma is at most 0.2 m, a third of the
# scale's prior on a keypoint distance (docs/depth-bias.md, "The scale taught by depth out
# to 5 m").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/teach6.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 6.0
