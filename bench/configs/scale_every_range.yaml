# default.yaml with the person's scale estimated and taught by depth at every range
# (docs/depth-bias.md, docs/scale-and-ego.md), for the development worlds:
#   python bench/held_out.py --development --config bench/configs/scale_every_range.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  consider:
    enabled: false       # as measured (bench/results/development/): before the consider analysis
  scale:
    enabled: true
    teach_correlation_s: 0.0   # as measured: before default.yaml's 1 s
    teach_max_depth_m: .inf
  smoother:
    accel_sigma_mps2: 1.0
    velocity_tau_s: 0.0    # as measured (bench/results/development/): default.yaml's then
