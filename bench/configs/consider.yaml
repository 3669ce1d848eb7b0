# default.yaml with the reported variance carrying the errors every frame shares: the
# keypoint's scale (sigma scale.initial_sigma) and the depth's overshoot (sigma
# depth_noise.overshoot_sigma_per_m per metre past its start) as consider parameters
# (estimators/consider.py), for the development worlds and the follow tuning seeds:
#   python bench/held_out.py --development --config bench/configs/consider.yaml
#   python bench/follow.py --first-seed 4 --config bench/configs/consider.yaml
extends: overshoot_prior.yaml
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
  consider:
    enabled: true
