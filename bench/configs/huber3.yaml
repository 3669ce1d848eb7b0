# default.yaml (2026-12-23) with the smoother's Huber loss starting at 3.0 sigmas of a depth
# reading's own sigma (1.345 in default.yaml): inside the chi2 gate a reading then keeps
# more of its weight when the person moves faster than the motion model expects
# (docs/depth-bias.md, "The Huber loss from the reading's own 2 or 3 sigmas").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/huber3.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  scale:
    teach_max_depth_m: 4.0   # as measured: before default.yaml's 5.0 (2026-12-24)
  smoother:
    robust_threshold: 3.0
