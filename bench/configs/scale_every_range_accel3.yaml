# default.yaml (density 3 m/s^2) with the person's scale estimated and taught by depth at
# every range, for the development worlds and the follow tuning seeds:
#   python bench/held_out.py --development --config bench/configs/scale_every_range_accel3.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/scale_every_range_accel3.yaml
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
    velocity_tau_s: 0.0    # as measured (follow tuning seeds): constant velocity then
