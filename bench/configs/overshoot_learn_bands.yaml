# overshoot_learn.yaml with the reported variance's overshoot fitted per band of 1.5 m past
# 4 m (4-5.5, 5.5-7, 7-8.5, 8.5-10 m: issue 14's 4-7 and 7-10 m bands halved), each band's
# prior weighing as 1 s of readings at its centre, no floor: the weights keep the one slope
# with its 0.1 floor (docs/depth-bias.md).
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_learn_bands.yaml
extends: overshoot_learn.yaml
estimator:
  depth_noise:
    overshoot_learn_bands_m: 1.5
