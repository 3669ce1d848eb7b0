# overshoot_learn.yaml without a floor: the prior 0.1 m per metre past 4 m weighs only as
# its 1 s of readings 3 m past the start, so a camera seen to agree with the keypoint past
# the start is trusted more than the prior says (docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn_nofloor.yaml
extends: overshoot_learn.yaml
estimator:
  depth_noise:
    overshoot_learn_floor: none
