# default.yaml with the smoother's white-acceleration density at 1 m/s^2, its value until
# 2026-12-18 (bench/results/development/accel1/ was measured with it):
#   python bench/held_out.py --development --config bench/configs/accel1.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  consider:
    enabled: false       # as measured (bench/results/development/): before the consider analysis
  smoother:
    accel_sigma_mps2: 1.0
    velocity_tau_s: 0.0
