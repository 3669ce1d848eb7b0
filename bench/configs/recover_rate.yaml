# default.yaml (2026-12-24) with the gate's lock-out recovery refused to a run of rejections
# that began with a jump away from an established depth track (farther than 6 m/s, the
# keypoint check's relative speed, plus 3 innovation sigmas from the last accepted reading;
# docs/depth-bias.md, "A lock-out recovery that does not follow a jump").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/recover_rate.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 6.0
