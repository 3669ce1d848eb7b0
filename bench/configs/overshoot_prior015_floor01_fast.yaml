# overshoot_prior02_floor01_fast.yaml with the prior at 0.15 m per metre instead of 0.2.
# Written after that file's sweep had been read: it lowered every scenario's RMSE and
# brought 7-10 m's NEES from 1.61 to 0.79, but over-covered outdoors (NEES 0.64-0.69, 98%
# within 2 sigma), cost the unbiased family 4.0% and the running loop's minimum 3%.
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_prior015_floor01_fast.yaml --seeds 20
extends: overshoot_prior02_floor01_fast.yaml
estimator:
  depth_noise:
    overshoot_sigma_per_m: 0.15
