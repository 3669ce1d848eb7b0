# default.yaml with the smoother's white-acceleration density at 3 m/s^2 (a person who
# starts to run or stops reaches several m/s^2; 1.0 lagged a runner) and a constant
# velocity (default.yaml's velocity now reverts: velocity_tau1.yaml). The run that chose
# the density:
#   python bench/held_out.py --development --config bench/configs/accel3.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/accel3.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  consider:
    enabled: false       # as measured (bench/results/development/): before the consider analysis
  smoother:
    accel_sigma_mps2: 3.0
    velocity_tau_s: 0.0
