# default.yaml with the depth overshoot's prior at 0.2 m per metre past 4 m (a camera not
# yet seen may overshoot twice as much as 0.1 allows) and its floor kept at 0.1
# (`overshoot_learn_floor: fixed`): a camera seen to agree with the calibrated keypoint is
# trusted as before (docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_prior02_floor01.yaml --seeds 20
extends: history6.yaml
estimator:
  depth_noise:
    overshoot_sigma_per_m: 0.2
    overshoot_learn_floor: fixed
    overshoot_learn_floor_per_m: 0.1
