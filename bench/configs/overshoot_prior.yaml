# default.yaml as it was before it learnt the overshoot's sigma (2026-12-22): the prior,
# 0.1 m per metre past 4 m, fixed. The comparisons measured against that default build on
# this file, so that their documented numbers rerun as measured; the development sweep's
# "default.yaml" row before the change:
#   PYTHONPATH=. python bench/dev_sweep.py --config bench/configs/overshoot_prior.yaml
extends: history6.yaml
estimator:
  depth_noise:
    overshoot_learn_s: 0.0
    overshoot_learn_weights: interval
    overshoot_learn_bands_m: 0.0
    overshoot_learn_bands_grow: false
    edge_band_fraction: 0.0
