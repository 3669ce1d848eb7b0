# default.yaml (2026-12-24) with each depth reading weighed by the overshoot of its own
# 1.5 m band past the start (max(prior, the band's fit, no band below a nearer one's)), as
# the reported variance already is, in place of the one slope fitted over every range
# (docs/depth-bias.md, "The readings' weights take their band's overshoot").
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/bands_weights.yaml --seeds 20
extends: default
estimator:
  gate:
    recover_max_rate_mps: 0.0   # as measured: before default.yaml's 6.0 (2026-12-24)
  depth_noise:
    overshoot_learn_bands_weights: true
