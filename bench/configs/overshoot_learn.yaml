# default.yaml before it learnt the overshoot (overshoot_prior.yaml) with the depth
# camera's overshoot sigma learnt from the sensors' disagreement past its start
# (depth_noise.overshoot_learn_s, estimators/overshoot.py), the prior 0.1 m per metre past
# 4 m counting as 1 s of readings 3 m past the start:
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    overshoot_learn_s: 1.0
