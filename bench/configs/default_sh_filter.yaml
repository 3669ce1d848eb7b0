# default.yaml with Algorithm 1's S-H derivative filter, with a 3-sigma noise allowance.
# For measuring the filter's effect:
#   python bench/held_out.py --development --config bench/configs/default_sh_filter.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  keypoint_derivative:
    enabled: true
    max_rate_mps: 3.0
    k_sigma: 3.0
