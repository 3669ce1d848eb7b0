# default.yaml (the consider analysis on) with the person's scale estimated, taught by depth
# within scale.teach_max_depth_m (4 m), for the development worlds and the follow tuning
# seeds:
#   python bench/held_out.py --development --config bench/configs/consider_scale.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/consider_scale.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: true
    teach_correlation_s: 0.0   # as measured: before default.yaml's 1 s
