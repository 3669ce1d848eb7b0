# default.yaml as it is since 2026-12-18: the smoother's white-acceleration density at
# 3 m/s^2 (a person who starts to run or stops reaches several m/s^2; 1.0 lagged a runner).
# Named for the development run that chose it:
#   python bench/held_out.py --development --config bench/configs/accel3.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/accel3.yaml
extends: default
estimator:
  smoother:
    accel_sigma_mps2: 3.0
