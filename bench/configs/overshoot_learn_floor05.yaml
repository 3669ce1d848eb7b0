# overshoot_learn.yaml with half the prior (0.05 m per metre past 4 m): with the sigma
# learnt, the prior is the floor a camera with no sign of an overshoot keeps, not the
# spread between cameras that it had to cover when nothing was learnt.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn_floor05.yaml
extends: overshoot_learn.yaml
estimator:
  depth_noise:
    overshoot_sigma_per_m: 0.05
