# default.yaml with `frontend.depth.sigma: mixture` (a second cluster of depth samples along
# the S-H line counts as a possible truth: reflection spikes, the background). Its effect:
#   python bench/held_out.py --development --config bench/configs/mixture_sigma.yaml
extends: overshoot_prior.yaml
frontend:
  depth:
    sigma: mixture
estimator:
  depth_noise:
    correlation_s: 0.0   # as measured: before default.yaml's 1 s
  scale:
    enabled: false       # as measured: before the scale was on in default.yaml
