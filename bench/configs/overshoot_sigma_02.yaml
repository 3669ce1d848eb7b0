# default.yaml with the depth overshoot's prior (and floor) at 0.2 m per metre past 4 m
# instead of 0.1: a camera population wider than the prior leaves the variance short where
# the keypoint cannot show the overshoot (a person who never came close enough to teach
# the scale; docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_sigma_02.yaml --seeds 20
extends: history6.yaml
estimator:
  depth_noise:
    overshoot_sigma_per_m: 0.2
